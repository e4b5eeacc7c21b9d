"""One range for every pose: ``evaluate_pose``, ``ik``, ``tolerance``,
``evaluate`` and ``prototype`` refuse with ``ValueError`` exactly the generated poses that
``uru3 eval --pose`` refuses (``0 <= xi_x <= π``, ``|xi_z|, |phi| <= 2π``, rad), with the CLI's
words after the place (``pose:`` or ``poses: row R, column K (NAME)``), and accept the others."""

import math
import os
import random
import subprocess

import numpy as np
import pytest

import uru3
from conftest import CLI, EXAMPLES

OPTIMUM = os.path.join(EXAMPLES, "optimum.toml")
NAMES = ("xi_z", "xi_x", "phi")
RANGES = ((-2 * math.pi, 2 * math.pi), (0.0, math.pi), (-2 * math.pi, 2 * math.pi))


def generated(seed, count):
    """Poses inside (ends included) and with one angle outside (just past an end, degrees typed
    for radians, far out), with the index of the angle outside (None inside)."""
    rng = random.Random(seed)
    for _ in range(count):
        p = []
        for lo, hi in RANGES:
            p.append(rng.choice([lo, hi, math.nextafter(hi, 0), 0.0, rng.uniform(lo, hi)]))
        if rng.random() < 0.5:
            yield tuple(p), None
            continue
        k = rng.randrange(3)
        lo, hi = RANGES[k]
        p[k] = rng.choice([
            math.nextafter(hi, math.inf), math.nextafter(lo, -math.inf),
            rng.uniform(hi, 360.0), rng.uniform(-360.0, lo), rng.uniform(360.0, 1e12),
            -rng.uniform(360.0, 1e12),
        ])
        yield tuple(p), k


def cli_refusal(pose):
    """`uru3 eval --pose`'s range refusal after `--pose: ` (None when it is not refused)."""
    if not os.path.exists(CLI):
        pytest.fail(f"{CLI}: no uru3 binary (run `cargo build --release` or set URU3_BIN)")
    text = ",".join(repr(float(v)) for v in pose)
    r = subprocess.run([CLI, "eval", "--design", OPTIMUM, "--pose", text], capture_output=True, text=True)
    if r.returncode == 0:
        return None
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert line.startswith("error: --pose: ") and "is out of range" in line, line
    return line[len("error: --pose: "):]


def refusal(call):
    """The ValueError text of `call()`, or None."""
    try:
        call()
    except ValueError as e:
        return str(e)
    return None


@pytest.mark.parametrize("seed", range(4))
def test_every_pose_taking_function_has_the_cli_range(seed):
    d = uru3.Design.from_file(OPTIMUM)
    for pose, k in generated(seed, 16):
        want = cli_refusal(pose)
        assert (want is None) == (k is None), (pose, want)
        arr = np.array([pose], dtype=np.float64)
        single = {
            "evaluate_pose": lambda: uru3.evaluate_pose(d, pose),
            "ik": lambda: uru3.ik(d, pose),
            "tolerance": lambda: uru3.tolerance(d, pose, samples=8),
        }
        rows = {
            "evaluate": lambda: uru3.evaluate(d, arr),
            "prototype": lambda: uru3.prototype(d, arr),
        }
        for name, call in single.items():
            got = refusal(call)
            if want is None:
                assert got is None or "out of range" not in got, (name, pose, got)
            else:
                assert got == f"pose: {want}", (name, pose, got)
        for name, call in rows.items():
            got = refusal(call)
            if want is None:
                assert got is None or "out of range" not in got, (name, pose, got)
            else:
                after = want[len(NAMES[k]):]
                assert got == f"poses: row 0, column {k} ({NAMES[k]}){after}", (name, pose, got)


def test_the_first_bad_row_is_named():
    d = uru3.Design.from_file(OPTIMUM)
    poses = np.tile([0.3, 0.5, 0.9], (50, 1))
    poses[17, 1] = 30.0
    poses[30, 2] = math.nan
    with pytest.raises(ValueError, match=r"row 17, column 1 \(xi_x\): 30 is out of range: it must lie in \[0, 3.14159"):
        uru3.evaluate(d, poses)
