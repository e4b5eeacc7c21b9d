"""The boundary between Python and the native module: every refusal is an ordinary Python
exception of the kind Python users expect, never a panic, and memory is not kept for ever.

- A panic in the native code is a ``RuntimeError`` (an ``Exception``), not PyO3's
  ``PanicException``; every exported function, called with generated bad arguments, raises only
  ``TypeError`` or ``ValueError``.
- Arrays that cannot be read in place (misaligned views at every byte offset, other byte orders
  and dtypes, in both orders, for ``poses`` and for ``out``) raise ``ValueError``.
- Whole numbers of any size out of range raise ``ValueError`` with the CLI's message; a value of
  the wrong type (text where a number belongs, a float where a whole number belongs, a bool)
  raises ``TypeError``.
- ``Design.from_toml`` reads at most 1 MiB, as files are read; ``ik``'s refusal is in words.
- ``Design.to_file`` refuses what is not a regular file and leaves no temporary file.
- ``evaluate``'s scratch is freed after a call over 2**20 rows.
"""

import math
import os
import re
import stat

import numpy as np
import pytest

import uru3
from uru3 import _uru3
from conftest import EXAMPLES

REFERENCE = os.path.join(EXAMPLES, "reference.toml")
OPTIMUM = os.path.join(EXAMPLES, "optimum.toml")


def mechanism():
    return uru3.Mechanism(rp=1.0, rb=0.8, psi=math.radians(55.0), zeta=0.1, l2=1.2, l3=1.3)


def test_a_panic_is_a_runtime_error_not_a_panic_exception():
    with pytest.raises(RuntimeError, match=r"uru3._panic_for_test: internal error .*: boom") as e:
        _uru3._panic_for_test("boom")
    assert isinstance(e.value, Exception)


def misaligned(n, offset, order):
    """An (n, 3) float64 view `offset` bytes into a byte buffer (C or Fortran order)."""
    buf = np.zeros(n * 3 * 8 + 8, np.uint8)
    a = buf[offset : offset + n * 3 * 8].view("<f8")
    return a.reshape(n, 3) if order == "C" else a.reshape(3, n).T


@pytest.mark.parametrize("offset", range(1, 8))
@pytest.mark.parametrize("n", [1, 5, 17, 4097])
@pytest.mark.parametrize("order", ["C", "F"])
def test_misaligned_poses_are_value_errors(offset, n, order):
    a = misaligned(n, offset, order)
    assert not a.flags.aligned
    with pytest.raises(ValueError, match="not aligned"):
        uru3.evaluate(mechanism(), a)


def test_the_repro_of_a_misaligned_array():
    buf = np.zeros(121, np.uint8)
    a = buf[1:].view("<f8").reshape(5, 3)
    with pytest.raises(ValueError, match="poses: the array is not aligned"):
        uru3.evaluate(mechanism(), a)


@pytest.mark.parametrize("offset", range(1, 8))
@pytest.mark.parametrize("column", ["error_index", "det_m", "min_limb_measure"])
def test_misaligned_out_arrays_are_value_errors(offset, column):
    # `status` (uint8) is left out: a one-byte column is aligned at every offset.
    poses = np.full((6, 3), 0.3)
    out = uru3.evaluate(mechanism(), poses)
    dtype = out[column].dtype
    assert dtype.itemsize == 8
    buf = np.zeros(6 * dtype.itemsize + 8, np.uint8)
    out[column] = buf[offset : offset + 6 * dtype.itemsize].view(dtype)
    with pytest.raises(ValueError, match=rf"out\['{column}'\].*not aligned"):
        uru3.evaluate(mechanism(), poses, out=out)


@pytest.mark.parametrize(
    "dtype", [">f8", "<f4", ">f4", "f2", "i8", "u1", "c16", "O", "U3", "S8", "bool", "longdouble"]
)
@pytest.mark.parametrize("order", ["C", "F"])
def test_other_dtypes_are_value_errors(dtype, order):
    a = np.zeros((4, 3), dtype=dtype, order=order)
    with pytest.raises(ValueError, match="poses"):
        uru3.evaluate(mechanism(), a)


# Generated bad arguments for every function of the native module: each call must raise
# TypeError or ValueError (an Exception); a PanicException derives from BaseException only.
BAD = [None, "x", b"\xff", 1.5, -1, 2**70, -(2**70), float("nan"), float("inf"), True, (), (1, 2),
       ("a", "b", "c"), [1.0, 2.0, 3.0, 4.0], np.zeros((2, 2)), object(), {"a": 1}]


def calls():
    d = uru3.Design.from_file(REFERENCE)
    m = mechanism()
    pose = (0.3, 0.5, 0.9)
    yield "evaluate", lambda b: _uru3.evaluate(m, b)
    yield "evaluate out", lambda b: _uru3.evaluate(m, np.zeros((2, 3)), b)
    yield "evaluate target", lambda b: _uru3.evaluate(b, np.zeros((2, 3)))
    yield "evaluate_pose_json", lambda b: _uru3.evaluate_pose_json(d, b)
    yield "ik_json", lambda b: _uru3.ik_json(m, b)
    yield "fk_json", lambda b: _uru3.fk_json(d, b)
    yield "tolerance_json samples", lambda b: _uru3.tolerance_json(d, pose, b, 1, "uniform")
    yield "tolerance_json seed", lambda b: _uru3.tolerance_json(d, pose, 10, b, "uniform")
    yield "tolerance_json distribution", lambda b: _uru3.tolerance_json(d, pose, 10, 1, b)
    yield "design_json spec", lambda b: _uru3.design_json(b, 5.0, None, None, None, None, None)
    yield "design_json xi_x_max", lambda b: _uru3.design_json(None, b, None, None, None, 1, None)
    yield "design_json seed", lambda b: _uru3.design_json(None, 5.0, None, None, b, None, None)
    # (None would run the paper's design: it is the default, not a bad value.)
    yield "design_json budget", lambda b: b is None or _uru3.design_json(None, None, None, None, None, b, None)
    yield "Mechanism", lambda b: uru3.Mechanism(rp=b, rb=0.8, psi=1.0, zeta=0.1, l2=1.2, l3=1.3)
    yield "Mechanism elbow", lambda b: uru3.Mechanism(1.0, 0.8, 1.0, 0.1, 1.2, 1.3, b)
    yield "Mechanism elbow sign", lambda b: uru3.Mechanism(1.0, 0.8, 1.0, 0.1, 1.2, 1.3, (1, b, 1))
    yield "Mechanism.from_file", lambda b: uru3.Mechanism.from_file(b)
    yield "Design.from_file", lambda b: uru3.Design.from_file(b)
    yield "Design.from_toml", lambda b: uru3.Design.from_toml(b)
    yield "Design.to_file", lambda b: d.to_file(b)
    yield "Design.phi", lambda b: d.phi(b, 0.1)
    yield "Design.grid", lambda b: uru3.Design.from_file(OPTIMUM).grid(b, 3)
    yield "Design.grid n_z", lambda b: uru3.Design.from_file(OPTIMUM).grid(3, b)
    yield "evaluate_pose", lambda b: uru3.evaluate_pose(d, b)
    yield "ik", lambda b: uru3.ik(d, b)
    yield "fk", lambda b: uru3.fk(d, b)
    yield "tolerance samples", lambda b: uru3.tolerance(d, pose, samples=b)
    yield "tolerance seed", lambda b: uru3.tolerance(d, pose, samples=10, seed=b)
    yield "design xi_x_max", lambda b: uru3.design(xi_x_max=b, budget=1)
    yield "design zeta", lambda b: uru3.design(zeta=b, budget=1)
    yield "design seed", lambda b: uru3.design(xi_x_max=5.0, seed=b)
    yield "design budget", lambda b: b is None or uru3.design(budget=b)
    yield "design field", lambda b: uru3.design(field=b, budget=1)


CALLS = list(calls())


@pytest.mark.parametrize("name, call", CALLS, ids=[c[0] for c in CALLS])
def test_every_function_refuses_bad_arguments_with_type_or_value_errors(name, call, tmp_path, monkeypatch):
    # A text argument is a valid file name for to_file: written in a folder of the test's own.
    monkeypatch.chdir(tmp_path)
    for b in BAD:
        try:
            call(b)
        except (TypeError, ValueError):
            pass
        except BaseException as e:  # noqa: B902 - what must never come out
            pytest.fail(f"{name}({b!r}) raised {type(e).__name__}: {e}")
        # Some values are valid for some arguments (a float where a float belongs): fine.


@pytest.mark.parametrize("budget", [2**64, 2**70, 2**200, -1, -(2**70), 10**30])
def test_a_budget_of_any_size_is_refused_with_the_clis_message(budget):
    with pytest.raises(ValueError, match=rf"^--budget: {budget} must be in 10..=10000000$"):
        uru3.design(budget=budget)


@pytest.mark.parametrize("seed", [2**64, 2**70, -1, -(2**80)])
def test_a_seed_of_any_size_is_refused(seed):
    with pytest.raises(ValueError, match=rf"seed: expected a whole number from 0 to {2**64 - 1}, got {seed}"):
        uru3.design(xi_x_max=5.0, seed=seed)
    with pytest.raises(ValueError, match=rf"seed: .* got {seed}"):
        uru3.tolerance(uru3.Design.from_file(REFERENCE), (0.3, 0.5, 0.9), samples=10, seed=seed)


@pytest.mark.parametrize("samples", [2**64, 2**70, -5, 0])
def test_samples_of_any_size_are_refused(samples):
    with pytest.raises(ValueError, match=rf"samples: expected a whole number of samples from 1 to .*, got {samples}"):
        uru3.tolerance(uru3.Design.from_file(REFERENCE), (0.3, 0.5, 0.9), samples=samples)


@pytest.mark.parametrize("n", [2**64, 2**70, -3, 2**40])
def test_a_grid_of_any_size_is_refused(n):
    d = uru3.Design.from_file(OPTIMUM)
    with pytest.raises(ValueError, match="--grid: expected NXxNZ"):
        d.grid(n, n)


@pytest.mark.parametrize("sign", [2**64, 2**70, -(2**70), 0, 2])
def test_an_elbow_of_any_size_is_refused(sign):
    with pytest.raises(ValueError, match=rf"elbow: {sign} is not \+1 or -1"):
        uru3.Mechanism(1.0, 0.8, 1.0, 0.1, 1.2, 1.3, (1, sign, 1))


@pytest.mark.parametrize(
    "call",
    [
        lambda: uru3.design(xi_x_max="0.5"),
        lambda: uru3.design(zeta="0.1"),
        lambda: uru3.design(xi_x_max=True),
        lambda: uru3.design(budget=10.0),
        lambda: uru3.design(budget="10"),
        lambda: uru3.design(budget=True),
        lambda: uru3.design(seed=1.0),
        lambda: uru3.design(seed="1"),
        lambda: uru3.design(field=3),
        lambda: uru3.design(spec=3),
        lambda: uru3.ik(uru3.Design.from_file(REFERENCE), "abc"),
        lambda: uru3.ik(uru3.Design.from_file(REFERENCE), ("0.3", "0.5", "0.9")),
        lambda: uru3.evaluate_pose(uru3.Design.from_file(REFERENCE), (0.3, None, 0.9)),
        lambda: uru3.fk(uru3.Design.from_file(REFERENCE), (0.3, b"x", 0.9)),
        lambda: uru3.tolerance(uru3.Design.from_file(REFERENCE), (0.3, 0.5, 0.9), samples=1.5),
        lambda: uru3.tolerance(uru3.Design.from_file(REFERENCE), (0.3, 0.5, 0.9), samples="10"),
        lambda: uru3.tolerance(uru3.Design.from_file(REFERENCE), (0.3, 0.5, 0.9), distribution=1),
        lambda: uru3.Design.from_file(OPTIMUM).grid(3.0, 4),
        lambda: uru3.Mechanism(1.0, 0.8, 1.0, 0.1, 1.2, 1.3, (1, 1.0, 1)),
        lambda: uru3.Mechanism("1.0", 0.8, 1.0, 0.1, 1.2, 1.3),
    ],
)
def test_a_value_of_the_wrong_type_is_a_type_error(call):
    with pytest.raises(TypeError):
        call()


def test_numpy_numbers_are_numbers():
    d = uru3.Design.from_file(REFERENCE)
    a = uru3.ik(d, np.array([0.3, 0.5, 0.9]))
    b = uru3.ik(d, (np.float32(0.3), np.float64(0.5), np.float64(0.9)))
    assert a.pose.xi_x == b.pose.xi_x == 0.5
    g = uru3.Design.from_file(OPTIMUM).grid(np.int64(3), np.uint8(4))
    assert g.shape == (12, 3)


def design_text_of(size):
    """examples/reference.toml padded with a comment to exactly `size` bytes."""
    text = open(REFERENCE).read()
    pad = size - len(text.encode()) - 2
    return text + "#" + "x" * pad + "\n"


@pytest.mark.parametrize("extra", [1, 2, 1000, 9 * 2**20])
def test_from_toml_reads_at_most_one_mib(extra):
    with pytest.raises(ValueError, match=r"^t.toml: the design file is longer than 1048576 bytes \(1 MiB\)"):
        uru3.Design.from_toml(design_text_of(2**20 + extra), "t.toml")


def test_from_toml_reads_one_mib():
    text = design_text_of(2**20)
    assert len(text.encode()) == 2**20
    assert uru3.Design.from_toml(text).mechanism == uru3.Design.from_file(REFERENCE).mechanism


# Links too short to reach anywhere: every pose is refused.
SHORT = dict(rp=1.0, rb=1.4, psi=0.9, zeta=0.5, l2=0.3, l3=0.3)


@pytest.mark.parametrize("pose", [(0.3, 0.5, 0.9), (0.0, 0.0, 0.0), (4.0, 1e-300, -3.0), (-6.283185307179586, 2.5, 5e-324)])
def test_ik_refuses_in_words(pose):
    with pytest.raises(ValueError) as e:
        uru3.ik(uru3.Mechanism(**SHORT), pose)
    msg = str(e.value)
    # The pose in words, each number short and read back exactly.
    m = re.match(r"^pose \(([^,]+), ([^,]+), ([^)]+)\) rad: limb \d cannot reach: \|U2 - U1\| = ", msg)
    assert m, msg
    assert tuple(float(x) for x in m.groups()) == pose, msg
    assert "Pose" not in msg and "{" not in msg and "xi_z:" not in msg and len(msg) < 200, msg


def special(kind, path):
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        os.mkdir(path)
    elif kind == "socket":
        import socket

        s = socket.socket(socket.AF_UNIX)
        s.bind(str(path))
        s.close()
    elif kind == "link-to-folder":
        os.mkdir(str(path) + ".real")
        os.symlink(str(path) + ".real", path)
    elif kind == "dangling-link":
        os.symlink(str(path) + ".nowhere", path)


@pytest.mark.parametrize("kind", ["fifo", "folder", "socket", "link-to-folder", "dangling-link"])
def test_to_file_refuses_what_is_not_a_regular_file(tmp_path, kind):
    d = uru3.Design.from_file(REFERENCE)
    target = tmp_path / "t.toml"
    special(kind, target)
    before = sorted((p, os.lstat(tmp_path / p).st_mode) for p in os.listdir(tmp_path))
    with pytest.raises(ValueError, match=rf"^{target}: is .*not a regular file; refusing to replace it"):
        d.to_file(target)
    assert sorted((p, os.lstat(tmp_path / p).st_mode) for p in os.listdir(tmp_path)) == before


def device_node(folder, minor):
    """A node of the kernel's null (minor 3) or full (minor 7) driver made in `folder`, so that a
    test of a refusal never aims at the machine's own /dev (a regression would replace the node,
    not /dev/null). Without root, the machine's own node, which such a user cannot replace."""
    node = folder / f"dev-1-{minor}"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, minor))
        return str(node)
    except PermissionError:
        assert os.geteuid() != 0, "root cannot make a device node; refusing to test on /dev"
        return "/dev/full" if minor == 7 else "/dev/null"


def test_to_file_refuses_a_device_and_a_missing_folder(tmp_path):
    d = uru3.Design.from_file(REFERENCE)
    devices = tmp_path / "devices"
    devices.mkdir()
    for minor in (3, 7):
        dev = device_node(devices, minor)
        with pytest.raises(ValueError, match=rf"^{re.escape(dev)}: is a character device"):
            d.to_file(dev)
        assert stat.S_ISCHR(os.lstat(dev).st_mode)
    with pytest.raises(ValueError, match="missing/t.toml: cannot create a temporary file beside it"):
        d.to_file(tmp_path / "missing" / "t.toml")
    assert os.listdir(tmp_path) == ["devices"]
    assert sorted(os.listdir(devices)) == sorted(p for p in ("dev-1-3", "dev-1-7") if (devices / p).exists())


def test_to_file_through_a_link_replaces_the_file_it_names(tmp_path):
    d = uru3.Design.from_file(REFERENCE)
    real = tmp_path / "real.toml"
    real.write_text("old")
    os.chmod(real, 0o640)
    os.symlink(real, tmp_path / "link.toml")
    d.to_file(tmp_path / "link.toml")
    assert os.path.islink(tmp_path / "link.toml")
    assert real.read_text() == d.to_toml()
    assert stat.S_IMODE(os.stat(real).st_mode) == 0o640
    assert sorted(os.listdir(tmp_path)) == ["link.toml", "real.toml"]


def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.parametrize("order", ["C", "F"])
def test_scratch_over_two_to_the_twenty_rows_is_freed_after_the_call(order):
    m = mechanism()
    n = 3 * 2**20
    uru3.evaluate(m, np.zeros((8, 3)))  # the module and the pool loaded
    before = rss()
    poses = np.asfortranarray(np.full((n, 3), 0.4)) if order == "F" else np.full((n, 3), 0.4)
    out = uru3.evaluate(m, poses)
    assert out["status"].shape == (n,)
    del out, poses
    grown = rss() - before
    # Kept: at most 64 bytes per row of 2**20 rows (64 MiB); the call's scratch was 64 or 40
    # bytes per row of 3·2**20 (192 or 120 MiB).
    assert grown < 80 * 2**20, f"{grown / 2**20:.0f} MiB kept after the call"
    print(f"order {order}: {grown / 2**20:.1f} MiB kept after a {n}-row call")
