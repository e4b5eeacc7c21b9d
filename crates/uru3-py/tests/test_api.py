"""The rest of the Python API against the CLI: `evaluate_pose` is `eval --pose --json`, `fk` is
`fk --theta --json`, `tolerance` is `tolerance --pose --json`, `design` is `uru3 design` for the
same seed; `ik` agrees with `fk` (an independent route); files and bad input raise ValueError."""

import json
import math
import os

import numpy as np
import pytest

import uru3
from conftest import EXAMPLES, cli

REFERENCE = os.path.join(EXAMPLES, "reference.toml")
HARDWARE = os.path.join(EXAMPLES, "hardware.toml")
POSE = (0.3, 0.5, 0.9)


def pose_arg(p):
    return ",".join(repr(x) for x in p)


@pytest.mark.parametrize("path", [REFERENCE, HARDWARE])
@pytest.mark.parametrize("pose", [POSE, (0.0, 0.0, 0.0), (1.0, 2.5, 0.2)])
def test_evaluate_pose_is_the_clis_json(path, pose):
    got = uru3.evaluate_pose(uru3.Design.from_file(path), pose)
    want = json.loads(cli("eval", "--design", path, "--pose", pose_arg(pose), "--json"))
    assert got.to_dict() == want
    assert got.status == want["status"]
    if want["status"] == "ok":
        assert got.limbs[2].theta == want["limbs"][2]["theta"]
    assert ("hardware" in got) == (path == HARDWARE and want["status"] != "unreachable")


def test_a_mechanism_alone_uses_the_default_angle_tolerance():
    d = uru3.Design.from_file(REFERENCE)
    a = uru3.evaluate_pose(d.mechanism, POSE)
    b = uru3.evaluate_pose(d, POSE)
    assert d.angle_tolerance == 1e-4
    assert a == b


def test_ik_agrees_with_fk_and_eval():
    d = uru3.Design.from_file(REFERENCE)
    ik = uru3.ik(d, POSE)
    ev = uru3.evaluate_pose(d, POSE)
    assert [l.theta for l in ik.limbs] == [l["theta"] for l in ev.to_dict()["limbs"]]
    assert ik.actuated == [l.theta[0] for l in ik.limbs]
    # Forward kinematics at those actuated angles assembles the pose's rotation among its
    # solutions (an independent route: the eight-root solve).
    sols = uru3.fk(d, ik.actuated)
    r = np.array(ik.rotation)
    assert min(np.abs(np.array(s.rotation) - r).max() for s in sols) < 1e-9
    # U1 = −rhoB·w1 and U2 = rhoP·w5 (CONVENTIONS §1): the centres lie on their axes through O.
    for l in ik.limbs:
        assert abs(np.linalg.norm(np.cross(l.u1, l.w1))) < 1e-12
        assert abs(np.linalg.norm(np.cross(l.u2, l.w5))) < 1e-12
        assert abs(np.linalg.norm(np.subtract(l.j3, l.u1)) - 1.2) < 1e-12


def test_ik_out_of_reach_is_a_value_error():
    m = uru3.Mechanism(rp=1.0, rb=1.4, psi=0.9, zeta=0.5, l2=0.3, l3=0.3)
    with pytest.raises(ValueError, match="cannot reach"):
        uru3.ik(m, POSE)


def test_fk_is_the_clis_json():
    theta = uru3.ik(uru3.Design.from_file(REFERENCE), POSE).actuated
    got = uru3.fk(uru3.Design.from_file(REFERENCE), np.array(theta))
    want = json.loads(cli("fk", "--design", REFERENCE, "--theta", pose_arg(theta), "--json"))
    assert [s.to_dict() for s in got] == want
    assert len(got) >= 2


def test_tolerance_is_the_clis_json():
    got = uru3.tolerance(uru3.Design.from_file(REFERENCE), POSE, samples=2000, seed=7)
    want = json.loads(
        cli("tolerance", "--design", REFERENCE, "--pose", pose_arg(POSE), "--samples", "2000", "--seed", "7", "--json")
    )
    assert got.to_dict() == want
    again = uru3.tolerance(uru3.Design.from_file(REFERENCE), POSE, samples=2000, seed=7)
    assert again == got
    normal = uru3.tolerance(uru3.Design.from_file(REFERENCE), POSE, samples=500, distribution="normal")
    assert normal.distribution == "normal" and normal.seed == uru3.DEFAULT_SEED


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(samples=0), "samples"),
        (dict(seed=-1), "seed"),
        (dict(distribution="cauchy"), "expected uniform or normal, got 'cauchy'"),
    ],
)
def test_bad_tolerance_settings_are_value_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        uru3.tolerance(uru3.Design.from_file(REFERENCE), POSE, **kwargs)


@pytest.mark.parametrize(
    "call",
    [
        lambda d: uru3.evaluate_pose(d, (0.1, 0.2)),
        lambda d: uru3.evaluate_pose(d, (0.1, float("nan"), 0.2)),
        lambda d: uru3.fk(d, (0.1, 0.2, float("inf"))),
    ],
)
def test_bad_poses_are_value_errors(call):
    with pytest.raises(ValueError, match="pose|theta"):
        call(uru3.Design.from_file(REFERENCE))


def test_design_files_round_trip(tmp_path):
    d = uru3.Design.from_file(os.path.join(EXAMPLES, "optimum.toml"))
    out = tmp_path / "copy.toml"
    d.to_file(out)
    e = uru3.Design.from_file(out)
    assert e.to_toml() == d.to_toml()
    assert e.mechanism == d.mechanism
    assert not [p for p in os.listdir(tmp_path) if p != "copy.toml"], "a temporary file was left"
    # The saved field over the saved workspace: `eval --grid`'s poses, phi from the field.
    g = d.grid(3, 4)
    assert g.shape == (12, 3)
    assert g[5, 2] == d.phi(g[5, 1], g[5, 0])
    rows = cli("eval", "--design", os.path.join(EXAMPLES, "optimum.toml"), "--grid", "3x4").splitlines()[1:]
    assert [[float(x) for x in r.split(",")[:3]] for r in rows] == g.tolist()


def test_missing_and_bad_files_are_value_errors(tmp_path):
    missing = str(tmp_path / "nope.toml")
    for load in (uru3.Design.from_file, uru3.Mechanism.from_file):
        with pytest.raises(ValueError, match="nope.toml"):
            load(missing)
    bad = tmp_path / "bad.toml"
    bad.write_text("[mechanism]\nrp = 1.0\nrb = -2\npsi = 1\nzeta = 0\nl2 = 1\nl3 = 1\n")
    with pytest.raises(ValueError, match=r"bad.toml:3: mechanism.rb: rb = -2 is out of range"):
        uru3.Design.from_file(bad)
    with pytest.raises(ValueError, match="no \\[field\\]"):
        uru3.Design.from_file(REFERENCE).phi(0.1, 0.2)
    with pytest.raises(ValueError, match="--grid needs"):
        uru3.Design.from_file(REFERENCE).grid(3, 4)


def test_records_read_like_objects():
    r = uru3.evaluate_pose(uru3.Design.from_file(REFERENCE), POSE)
    assert r.error_index == r["error_index"] and "det_q" in r
    with pytest.raises(AttributeError, match="no field 'nope'"):
        r.nope
    with pytest.raises(AttributeError):
        r.status = "x"


# A small design: a low inclination and a small budget, about 6 s on two cores.
SMALL = dict(xi_x_max=0.8, seed=3, budget=60)


def test_design_equals_the_cli_for_the_same_seed(tmp_path):
    calls = []
    result = uru3.design(progress=lambda *a: calls.append(a), **SMALL)
    out = tmp_path / "out"
    cli("design", "--xi-x-max", "0.8", "--seed", "3", "--budget", "60", "--out", str(out), "--quiet")
    want = json.loads((out / "summary.json").read_text())
    got = result.summary.to_dict()
    for timing in ("seconds", "stage_seconds"):
        assert timing in got
        got.pop(timing), want.pop(timing)
    assert got == want
    assert result.toml == (out / "design.toml").read_text()
    assert result.design.to_toml() == uru3.Design.from_file(out / "design.toml").to_toml()
    # Progress: each stage announced with (stage, 0, 0, nan), then evaluations counted up.
    stages = [c[0] for c in calls if c[2] == 0]
    assert stages and stages[0] == "search by surface bound"
    counted = [c for c in calls if c[2] > 0]
    assert counted and all(0 < c[1] <= c[2] for c in counted)


class Bar:
    """The part of tqdm's interface the adapter uses."""

    def __init__(self):
        self.n, self.total, self.descriptions, self.postfix = 0, None, [], None

    def update(self, k):
        self.n += k

    def reset(self, total=None):
        self.n, self.total = 0, total

    def set_description(self, d):
        self.descriptions.append(d)

    def set_postfix_str(self, s):
        self.postfix = s


def test_design_drives_a_tqdm_like_bar_and_raises_the_callbacks_error():
    bar = Bar()
    uru3.design(progress=bar, **SMALL)
    assert bar.descriptions[0] == "search by surface bound"
    assert bar.postfix.startswith("best ")

    def fail(*a):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        uru3.design(progress=fail, **SMALL)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(xi_x_max=5.0), "--xi-x-max: 5 is out of range"),
        (dict(field="spline"), "--field: 'spline' must be"),
        (dict(budget=1), "--budget: 1 must be in"),
        (dict(seed=-1), "seed"),
        (dict(spec="/nonexistent/spec.toml"), "/nonexistent/spec.toml"),
    ],
)
def test_bad_design_settings_are_value_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        uru3.design(**kwargs)
