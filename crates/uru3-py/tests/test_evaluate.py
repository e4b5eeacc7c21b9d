"""`uru3.evaluate` against `uru3 eval --poses`: the same rows give the same bits, every column;
bad arrays raise ValueError; the GIL is released while the kernel runs."""

import csv
import math
import os
import threading
import time

import numpy as np
import pytest

import uru3
from conftest import EXAMPLES, cli

# Links short enough that about half the poses are out of reach: ok, unreachable and singular
# rows mixed.
SHORT = dict(rp=1.0, rb=1.4, psi=0.9, zeta=0.5, l2=1.5, l3=1.5, elbow=(1, -1, 1))
SHORT_TOML = """[mechanism]
rp = 1.0
rb = 1.4
psi = 0.9
zeta = 0.5
l2 = 1.5
l3 = 1.5
elbow = [1, -1, 1]

[tolerance]
angle = 1e-4
"""


def reference():
    # examples/reference.toml (CONVENTIONS §6).
    return uru3.Mechanism(rp=1.0, rb=0.8, psi=math.radians(55.0), zeta=0.1, l2=1.2, l3=1.3)


def random_poses(n, seed=5):
    rng = np.random.default_rng(seed)
    poses = np.column_stack(
        [rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 3.0, n), rng.uniform(-math.pi, math.pi, n)]
    )
    # Exactly singular rows too (the vertical with zero torsion is a constraint singularity).
    poses[::97] = 0.0
    return poses


def cli_rows(tmp_path, toml, poses):
    design = tmp_path / "design.toml"
    design.write_text(toml)
    path = tmp_path / "poses.csv"
    with open(path, "w") as f:
        f.write("xi_z,xi_x,phi\n")
        for row in poses:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    return list(csv.DictReader(cli("eval", "--design", str(design), "--poses", str(path)).splitlines()))


def test_every_column_equals_the_cli_bit_for_bit(tmp_path):
    poses = random_poses(3000)
    got = uru3.evaluate(uru3.Mechanism(**SHORT), poses)
    rows = cli_rows(tmp_path, SHORT_TOML, poses)
    assert len(rows) == len(poses)
    assert set(got) == set(uru3.COLUMNS)
    statuses = [uru3.STATUS_NAMES.index(r["status"]) for r in rows]
    assert got["status"].dtype == np.uint8
    assert got["status"].tolist() == statuses
    for s in (uru3.OK, uru3.UNREACHABLE, uru3.SINGULAR):
        assert statuses.count(s) > 0, uru3.STATUS_NAMES[s]
    for name in uru3.COLUMNS[1:]:
        col = got[name]
        assert col.dtype == np.float64 and col.shape == (len(poses),)
        for i, r in enumerate(rows):
            if r[name] == "":
                assert math.isnan(col[i]), (name, i)
            else:
                # Bit for bit: the CLI writes the shortest digits that read back as the value.
                assert col[i] == float(r[name]), (name, i, col[i], r[name])


def test_a_design_evaluates_as_its_mechanism():
    d = uru3.Design.from_file(os.path.join(EXAMPLES, "reference.toml"))
    poses = random_poses(500, seed=2)
    a, b = uru3.evaluate(d, poses), uru3.evaluate(d.mechanism, poses)
    for k in uru3.COLUMNS:
        np.testing.assert_array_equal(a[k], b[k])


def test_fortran_order_and_c_order_give_the_same_bits():
    poses = random_poses(1000, seed=9)
    m = reference()
    a = uru3.evaluate(m, np.ascontiguousarray(poses))
    b = uru3.evaluate(m, np.asfortranarray(poses))
    for k in uru3.COLUMNS:
        np.testing.assert_array_equal(a[k], b[k])


def test_out_receives_every_value_in_place():
    # Arrays full of a sentinel: every element is overwritten (the kernel writes every row of
    # every column, the scalar path the rest), and the result equals a fresh call's.
    m = uru3.Mechanism(**SHORT)
    poses = random_poses(5000, seed=4)
    fresh = uru3.evaluate(m, poses)
    out = {k: np.full_like(v, 77) for k, v in fresh.items()}
    got = uru3.evaluate(m, poses, out=out)
    assert got is not out and all(got[k] is out[k] for k in uru3.COLUMNS)
    for k in uru3.COLUMNS:
        np.testing.assert_array_equal(out[k], fresh[k])
        assert not (out[k] == 77).any()


@pytest.mark.parametrize(
    "spoil, message",
    [
        (lambda o: o.pop("det_q"), "no array 'det_q'"),
        (lambda o: o.__setitem__("e2", np.zeros(3)), r"out\['e2'\]: expected a contiguous, aligned, writeable array of 4 rows"),
        (lambda o: o.__setitem__("status", np.zeros(4)), r"out\['status'\]: not a 1-D array"),
        (lambda o: o.__setitem__("e3", np.zeros(8)[::2]), r"out\['e3'\]: expected a contiguous"),
        (lambda o: o.__setitem__("e4", o["e3"]), r"out\['e4'\]"),
        (lambda o: o["det_m"].setflags(write=False), r"out\['det_m'\]"),
    ],
)
def test_bad_out_arrays_are_value_errors(spoil, message):
    poses = random_poses(4)
    out = uru3.evaluate(reference(), poses)
    spoil(out)
    with pytest.raises(ValueError, match=message):
        uru3.evaluate(reference(), poses, out=out)


def test_the_index_at_the_reference_pose():
    # CONVENTIONS §6 reference value, also asserted by the Rust kernel's tests.
    out = uru3.evaluate(reference(), np.array([[0.3, 0.5, 0.9]]))
    assert abs(out["error_index"][0] - 10.1660735361) < 1e-3
    assert out["status"][0] == uru3.OK


def test_an_empty_array_gives_empty_columns():
    out = uru3.evaluate(reference(), np.zeros((0, 3)))
    assert all(len(out[k]) == 0 for k in uru3.COLUMNS)


@pytest.mark.parametrize(
    "poses, message",
    [
        (np.zeros((4, 2)), r"shape \[4, 2\] is not \(n, 3\)"),
        (np.zeros(3), r"shape \[3\] is not \(n, 3\)"),
        (np.zeros((2, 3, 1)), r"is not \(n, 3\)"),
        (np.zeros((4, 3), dtype=np.int64), "dtype int64 is not float64"),
        (np.zeros((4, 3), dtype=np.float32), "dtype float32 is not float64"),
        (np.zeros((8, 3))[::2], "not contiguous"),
        ([[0.3, 0.5, 0.9]], "not a NumPy array"),
    ],
)
def test_bad_arrays_are_value_errors(poses, message):
    with pytest.raises(ValueError, match=message):
        uru3.evaluate(reference(), poses)


def test_a_non_finite_value_is_named_by_row_and_column():
    poses = random_poses(10)
    poses[7, 1] = np.nan
    with pytest.raises(ValueError, match=r"row 7, column 1 \(xi_x\): NaN is not finite"):
        uru3.evaluate(reference(), poses)
    poses[7, 1] = 0.1
    poses[2, 2] = np.inf
    with pytest.raises(ValueError, match=r"row 2, column 2 \(phi\): inf is not finite"):
        uru3.evaluate(reference(), poses)


def test_bad_mechanisms_are_value_errors():
    with pytest.raises(ValueError, match="rb"):
        uru3.Mechanism(rp=1.0, rb=-0.8, psi=1.0, zeta=0.1, l2=1.2, l3=1.3)
    with pytest.raises(ValueError, match="elbow: 0 is not"):
        uru3.Mechanism(rp=1.0, rb=0.8, psi=1.0, zeta=0.1, l2=1.2, l3=1.3, elbow=(1, 0, 1))


def test_the_gil_is_released_while_the_kernel_runs():
    # A Python thread counts while `evaluate` runs; were the GIL held for the kernel, it could not
    # run at all between the call's start and end (the array checks and copies are short).
    poses = random_poses(2_000_000, seed=1)
    m = reference()
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    uru3.evaluate(m, poses)
    t1 = time.perf_counter()
    stop.set()
    t.join()
    inside = [x for x in ticks if t0 + 0.2 * (t1 - t0) < x < t1 - 0.2 * (t1 - t0)]
    assert len(inside) > 100, (len(inside), t1 - t0)
