"""The calibration functions against the CLI: `prototype` writes the files of `uru3 prototype`,
`plan` the poses and summary of `uru3 calibrate plan`, `calibrate` the summary and design file of
`uru3 calibrate`, byte for byte for the same input; the identified errors are checked against the
prototype's truth (an independent route: the simulated mechanism), and bad input raises TypeError
or ValueError with the CLI's message."""

import json
import os

import numpy as np
import pytest

import uru3
from conftest import EXAMPLES, cli

OPTIMUM = os.path.join(EXAMPLES, "optimum.toml")
REFERENCE = os.path.join(EXAMPLES, "reference.toml")


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def calibration_errors(toml_text):
    """The `[calibration.errors]` table of a design file's text (`"name" = value` lines; read
    here by hand, as Python 3.10 has no TOML reader)."""
    section, errors = None, {}
    for line in toml_text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith("["):
            section = line
        elif section == "[calibration.errors]" and "=" in line:
            name, value = line.split("=", 1)
            errors[name.strip().strip('"')] = float(value)
    assert errors, "no [calibration.errors] in the truth"
    return errors


@pytest.fixture(scope="module")
def design():
    return uru3.Design.from_file(OPTIMUM)


@pytest.mark.parametrize(
    "kwargs, flags",
    [
        (dict(n=24, seed=5), ["--n", "24", "--seed", "5"]),
        (
            dict(n=20, seed=11, markers=4, orientation=False, sigma_marker=2e-6, outliers=1, outlier_size=0.02),
            ["--n", "20", "--seed", "11", "--markers", "4", "--no-orientation", "--sigma-marker", "2e-6",
             "--outliers", "1", "--outlier-size", "0.02"],
        ),
    ],
)
def test_prototype_writes_the_clis_files(tmp_path, design, kwargs, flags):
    got = uru3.prototype(design, **kwargs)
    out = tmp_path / "p"
    cli("prototype", "--design", OPTIMUM, *flags, "--out", str(out))
    assert got.measurements == read(out / "measurements.csv")
    assert got.truth == read(out / "truth.toml")
    assert got.markers == read(out / "markers.csv")
    assert got.summary.to_dict() == json.loads(read(out / "summary.json"))
    # The same seed, the same digits.
    assert uru3.prototype(design, **kwargs) == got


def test_prototype_at_given_poses_is_the_clis(tmp_path, design):
    # Poses of the design's field (its redundant rotation), where its loops close.
    poses = np.array([[0.5 * k, 0.2 + 0.05 * k, design.phi(0.2 + 0.05 * k, 0.5 * k)] for k in range(12)])
    pose_file = tmp_path / "poses.csv"
    pose_file.write_text("xi_z,xi_x,phi\n" + "".join(",".join(repr(float(x)) for x in r) + "\n" for r in poses))
    out = tmp_path / "p"
    cli("prototype", "--design", OPTIMUM, "--poses", str(pose_file), "--seed", "2", "--out", str(out))
    got = uru3.prototype(design, poses, seed=2)
    assert got.measurements == read(out / "measurements.csv")
    assert got.summary.to_dict() == json.loads(read(out / "summary.json"))
    # A list of rows is an array of rows; a mechanism alone works from given poses.
    assert uru3.prototype(design, poses.tolist(), seed=2).measurements == got.measurements
    assert uru3.prototype(design.mechanism, poses, seed=2).measurements.count("\n") == 13


def test_plan_is_the_clis(tmp_path, design):
    got = uru3.plan(design, n=16, seed=4)
    out = tmp_path / "plan"
    cli("calibrate", "plan", "--design", OPTIMUM, "--n", "16", "--seed", "4", "--out", str(out))
    assert got.summary.to_dict() == json.loads(read(out / "summary.json"))
    for name, poses in [("poses.csv", got.poses), ("random-poses.csv", got.random_poses)]:
        rows = [[float(x) for x in line.split(",")] for line in read(out / name).splitlines()[1:]]
        assert poses.shape == (16, 3)
        assert poses.tolist() == rows
    s = got.summary
    assert s.planned.worst_standard_error < s.random.worst_standard_error


def test_calibrate_is_the_clis_and_recovers_the_truth(tmp_path, design):
    proto = tmp_path / "p"
    cli("prototype", "--design", OPTIMUM, "--n", "60", "--seed", "8", "--out", str(proto))
    out = tmp_path / "c"
    cli(
        "calibrate", "--design", OPTIMUM, "--measurements", str(proto / "measurements.csv"),
        "--markers", str(proto / "markers.csv"), "--truth", str(proto / "truth.toml"), "--out", str(out),
    )
    got = uru3.calibrate(
        design, proto / "measurements.csv", markers=proto / "markers.csv", truth=str(proto / "truth.toml")
    )
    assert got.summary.to_dict() == json.loads(read(out / "summary.json"))
    assert got.toml == read(out / "design.toml")
    # In memory from the prototype: the same numbers under the prototype's names.
    p = uru3.prototype(design, n=60, seed=8)
    mem = uru3.calibrate(design, p)
    a, b = mem.summary.to_dict(), got.summary.to_dict()
    for s in (a, b):
        s["calibration"].pop("measurements")
    assert a == b
    # The truth, independently: each identified combination of the prototype's true errors
    # (read from its truth.toml here) is within 5 standard errors of its estimate.
    true_errors = calibration_errors(p.truth)
    identified = mem.summary.to_dict()["identified"]
    assert len(identified) > 40
    for i in identified:
        truth = sum(c["coefficient"] * true_errors.get(c["parameter"], 0.0) for c in i["combination"])
        assert truth == pytest.approx(i["truth"], rel=1e-9, abs=1e-15)
        assert abs(i["estimate"] - truth) < 5.0 * i["standard_error"], i["name"]
    held = mem.summary.truth.held_out
    assert held.rms_orientation_after < 0.2 * held.rms_orientation_before
    assert isinstance(mem.design, uru3.Design)
    # The calibrated design's [calibration] is what eval --pose uses.
    pose = (0.3, 0.5, 0.9)
    c = tmp_path / "calibrated.toml"
    mem.design.to_file(c)
    want = json.loads(cli("eval", "--design", str(c), "--pose", "0.3,0.5,0.9", "--json"))
    assert uru3.evaluate_pose(mem.design, pose).to_dict() == want


def test_calibrate_without_truth_or_markers(design):
    p = uru3.prototype(design, n=40, seed=9)
    plain = uru3.calibrate(design, p, truth=False)
    assert plain.summary.truth is None
    assert plain.summary.held_out.rows == 0
    held = uru3.calibrate(design, p, truth=False, held_out=5)
    assert held.summary.held_out.rows == 5
    assert uru3.calibrate(design, p, truth=False, held_out=0.25).summary.held_out.rows == 10
    unknown = uru3.calibrate(design, p, markers=False)
    assert unknown.summary.calibration.markers_given is False


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda d: uru3.prototype(d, n="20"), TypeError, "n: expected a whole number"),
        (lambda d: uru3.prototype(d, n=True), TypeError, "n: expected a whole number"),
        (lambda d: uru3.prototype(d, n=0), ValueError, "--n: expected a whole number of poses from 1"),
        (lambda d: uru3.prototype(d, seed=-1), ValueError, "--seed: expected a whole number from 0"),
        (lambda d: uru3.prototype(d, seed=2**70), ValueError, "--seed"),
        (lambda d: uru3.prototype(d, sigma_orientation="1e-5"), TypeError, "sigma_orientation: expected a number"),
        (lambda d: uru3.prototype(d, sigma_marker=-1.0), ValueError, "--sigma-marker: expected a number at least 0"),
        (lambda d: uru3.prototype(d, sigma_marker=float("nan")), ValueError, "--sigma-marker"),
        (lambda d: uru3.prototype(d, markers=0, orientation=False), ValueError, "nothing would be measured"),
        (lambda d: uru3.prototype(d, orientation=1), TypeError, "orientation: expected True or False"),
        (lambda d: uru3.prototype(d, n=5, outliers=6), ValueError, "more rows with a gross error than the 5 poses"),
        (lambda d: uru3.prototype(d, np.zeros((4, 2))), ValueError, "poses: shape [4, 2] is not (n, 3)"),
        (lambda d: uru3.prototype(d, np.zeros((0, 3))), ValueError, "poses: 0 rows"),
        (lambda d: uru3.prototype(d, np.array([[0.1, np.inf, 0.2]])), ValueError, "poses: row 0, column 1"),
        (lambda d: uru3.prototype(d.mechanism, n=10), ValueError, "--n needs the design's [workspace] and [field]"),
        (lambda d: uru3.plan(d, n=1001), ValueError, "--n: expected a whole number of poses from 1 to 1000"),
        (lambda d: uru3.plan(d, sigma_orientation=0.0), ValueError, "--sigma-orientation: expected a number above 0"),
        (lambda d: uru3.plan(d.mechanism), ValueError, "calibrate plan needs the design's [workspace]"),
        (lambda d: uru3.calibrate(d, 3), TypeError, "measurements: expected a file name"),
        (lambda d: uru3.calibrate(d, "/nonexistent/m.csv"), ValueError, "/nonexistent/m.csv"),
        (lambda d: uru3.calibrate(d, uru3.prototype(d, n=10), held_out=10), ValueError, "--held-out"),
        (lambda d: uru3.calibrate(d, uru3.prototype(d, n=10), held_out="2"), TypeError, "held_out"),
        (lambda d: uru3.calibrate(d, uru3.prototype(d, n=10), sigma_marker=0.0), ValueError, "--sigma-marker"),
    ],
)
def test_bad_input_is_refused_with_the_clis_message(design, call, error, message):
    with pytest.raises(error, match=None) as e:
        call(design)
    assert message in str(e.value)


def test_bad_measurement_text_names_its_line(tmp_path, design):
    p = uru3.prototype(design, n=10, seed=1)
    lines = p.measurements.splitlines()
    lines[3] = lines[3].replace(",", ",x", 1)
    bad = p._replace(measurements="\n".join(lines) + "\n")
    with pytest.raises(ValueError) as e:
        uru3.calibrate(design, bad)
    assert "<prototype>/measurements.csv:4: column theta2: 'x" in str(e.value)
    # The truth of another design is refused by name.
    other = uru3.prototype(uru3.Design.from_file(REFERENCE), np.array([[0.1, 0.4, 0.2]] * 3), seed=1)
    with pytest.raises(ValueError) as e:
        uru3.calibrate(design, p, truth=("other/truth.toml", other.truth))
    assert "the truth of another design" in str(e.value)
