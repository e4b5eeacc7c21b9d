"""`uru3 export mjcf` against MuJoCo itself: the exported model has the mechanism's 3 degrees of
freedom (15 hinges, 12 weld rows), its loops close exactly at qpos0, and at random reachable
poses MuJoCo's own constraint solve, with the actuators at `uru3.ik`'s actuated angles, puts the
platform at the pose's rotation and at one of `uru3.fk`'s assemblies. Every design uru3 accepts
exports a model MuJoCo compiles with 3 degrees of freedom, or is refused with a reason (a sweep
over random designs, sizes and poses, and poses approaching a singularity); and the model,
simulated by `mj_step`, reaches far commanded poses to 1e-3 rad well within a second.

Needs the `mujoco` package (PyPI; .ci/run installs it): without it the test fails, unless told
to skip by URU3_SKIP_MUJOCO=1 (which .ci/run does not set)."""

import math
import os
import subprocess
import time

import numpy as np
import pytest

import uru3
from conftest import CLI, EXAMPLES, cli

if os.environ.get("URU3_SKIP_MUJOCO") == "1":
    pytest.skip("SKIPPED mujoco test: URU3_SKIP_MUJOCO=1", allow_module_level=True)
import mujoco  # noqa: E402

POSE0 = (0.3, 0.5, 0.9)


def angle_between(a, b):
    """The rotation angle of aᵀb (rad), accurate near zero (from its skew part)."""
    m = a.T @ b
    s = np.linalg.norm([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]) / 2
    c = (np.trace(m) - 1) / 2
    return math.atan2(s, c)


@pytest.fixture(scope="module", params=["reference.toml", "hardware.toml"])
def model(request, tmp_path_factory):
    path = os.path.join(EXAMPLES, request.param)
    out = tmp_path_factory.mktemp("mjcf") / "model.xml"
    cli("export", "mjcf", "--design", path, "--out", str(out))
    return uru3.Design.from_file(path), mujoco.MjModel.from_xml_path(str(out))


class Closure:
    """MuJoCo's constraint solve with the actuated hinges held: Newton steps on the passive
    hinges over the weld residual (`efc_pos`, `efc_J`, computed by MuJoCo)."""

    def __init__(self, m):
        self.m, self.d = m, mujoco.MjData(m)
        self.act = [m.joint(f"limb{i}_theta1").dofadr[0] for i in (1, 2, 3)]
        self.qadr = [m.joint(f"limb{i}_theta1").qposadr[0] for i in (1, 2, 3)]
        self.passive = [k for k in range(m.nv) if k not in self.act]

    def residual(self):
        mujoco.mj_forward(self.m, self.d)
        return np.abs(self.d.efc_pos[: self.d.nefc]).max()

    def settle(self, theta):
        m, d = self.m, self.d
        for _ in range(50):
            d.qpos[self.qadr] = theta
            mujoco.mj_forward(m, d)
            r = d.efc_pos[: d.nefc].copy()
            if np.abs(r).max() < 1e-14:
                break
            jac = d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)[:, self.passive]
            dq = np.zeros(m.nv)
            dq[self.passive] = np.linalg.lstsq(jac, -r, rcond=None)[0]
            mujoco.mj_integratePos(m, d.qpos, dq, 1.0)
        return self.residual()


def test_the_model_has_three_degrees_of_freedom_and_closes_at_qpos0(model):
    design, m = model
    assert (m.nq, m.nv, m.njnt, m.nu, m.neq) == (15, 15, 15, 3, 2)
    c = Closure(m)
    assert c.residual() < 1e-12  # the welds hold at qpos0: the exported geometry closes
    assert c.d.nefc == 12
    # 15 hinges less 12 independent constraint rows: the Jacobian has full row rank.
    jac = c.d.efc_J[: c.d.nefc * m.nv].reshape(c.d.nefc, m.nv)
    assert np.linalg.matrix_rank(jac) == 12
    # qpos0 is the CONVENTIONS §3 joint angles at the pose (hinge ref), the platform at its rotation.
    ik = uru3.ik(design, POSE0)
    for i, limb in enumerate(ik.limbs, 1):
        for k in range(5):
            assert abs(c.d.qpos[m.joint(f"limb{i}_theta{k + 1}").qposadr[0]] - limb.theta[k]) < 1e-12
    platform = c.d.xmat[m.body("platform").id].reshape(3, 3)
    assert angle_between(np.array(ik.rotation), platform) < 1e-12


def test_mujoco_moves_as_uru3_says(model):
    design, m = model
    c = Closure(m)
    q0 = c.d.qpos.copy()
    theta0 = np.array(uru3.ik(design, POSE0).actuated)
    rng = np.random.default_rng(17)
    errors = []
    for _ in range(20):
        pose = tuple(p + rng.uniform(-0.3, 0.3) for p in POSE0)
        ik = uru3.ik(design, pose)
        theta = np.array(ik.actuated)
        # Along a straight path of the actuated angles from qpos0's (one assembly mode).
        c.d.qpos[:] = q0
        for s in np.linspace(0, 1, 11)[1:]:
            res = c.settle(theta0 + s * (theta - theta0))
        assert res < 1e-12
        platform = c.d.xmat[c.m.body("platform").id].reshape(3, 3)
        err = angle_between(np.array(ik.rotation), platform)
        errors.append(err)
        # One of fk's assemblies at these actuated angles is MuJoCo's.
        sols = uru3.fk(design, theta)
        assert min(angle_between(np.array(s.rotation), platform) for s in sols) < 1e-9
    print(f"MuJoCo platform vs uru3 pose over {len(errors)} poses: max {max(errors):.2e} rad")
    assert max(errors) < 1e-9


def test_a_pose_that_does_not_assemble_is_refused(tmp_path):
    short = tmp_path / "short.toml"
    short.write_text("[mechanism]\nrp = 1.0\nrb = 1.4\npsi = 0.9\nzeta = 0.5\nl2 = 0.3\nl3 = 0.3\n")
    out = tmp_path / "model.xml"
    r = subprocess.run(
        [CLI, "export", "mjcf", "--design", str(short), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    assert "does not assemble" in r.stderr and "short.toml" in r.stderr and "cannot reach" in r.stderr
    assert not out.exists()


def export(design_path, out, pose=None):
    """`uru3 export mjcf`: the completed process (never raises)."""
    args = [CLI, "export", "mjcf", "--design", str(design_path), "--out", str(out)]
    if pose is not None:
        args += ["--pose", ",".join(repr(float(p)) for p in pose)]
    return subprocess.run(args, capture_output=True, text=True)


def weld_rank_and_residual(m):
    """The rank of MuJoCo's weld rows at qpos0 and their largest residual."""
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    jac = d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)
    return np.linalg.matrix_rank(jac), np.abs(d.efc_pos[: d.nefc]).max(), d.nefc


def check_export(tmp_path, text, pose, tally):
    """Export `text` (a design file) at `pose`: either MuJoCo compiles it with 15 hinges, weld
    rows of rank 12 (3 degrees of freedom) closing at qpos0, or uru3 refuses it with exit status
    2 and one line naming the file."""
    path = tmp_path / "d.toml"
    path.write_text(text)
    out = tmp_path / "m.xml"
    if out.exists():
        out.unlink()
    r = export(path, out, pose)
    if r.returncode != 0:
        assert r.returncode == 2, (text, pose, r.stderr)
        line = r.stderr.strip()
        assert "\n" not in line and "d.toml" in line, (text, pose, r.stderr)
        assert not out.exists()
        tally["refused"] += 1
        kind = next((k for k in ("does not assemble", "is singular") if k in line), line)
        tally[kind] = tally.get(kind, 0) + 1
        return
    m = mujoco.MjModel.from_xml_path(str(out))
    rank, residual, nefc = weld_rank_and_residual(m)
    scale = max(1.0, float(text.split("rb = ")[1].split()[0]), float(text.split("rp = ")[1].split()[0]))
    assert (m.nv, nefc, m.nv - rank) == (15, 12, 3), (text, pose, rank)
    assert residual <= 1e-12 * scale, (text, pose, residual)
    tally["compiled"] += 1


def random_design(rng):
    """A design file uru3 accepts: rp from 1e-3 to 1e3, proportions mostly near buildable ones
    and sometimes at the ends of their ranges, and a random [hardware] with radii 0, tiny, or up
    to the largest allowed (10 rp)."""
    rp = 10 ** rng.uniform(-3, 3)
    ratio = (lambda lo, hi: 10 ** rng.uniform(math.log10(lo), math.log10(hi)))
    if rng.uniform() < 0.15:
        rb, l2, l3 = (ratio(1e-3, 1e3) for _ in range(3))
    else:
        rb, l2 = ratio(0.4, 2.5), ratio(0.6, 3.0)
        l3 = l2 * ratio(0.8, 1.25)
    psi = rng.uniform(0.3, 1.3)
    zeta = rng.uniform(-0.8, 0.8)
    text = (
        f"[mechanism]\nrp = {rp!r}\nrb = {rb * rp!r}\npsi = {psi!r}\nzeta = {zeta!r}\n"
        f"l2 = {l2 * rp!r}\nl3 = {l3 * rp!r}\n"
    )
    if rng.uniform() < 0.7:
        size = lambda: float(rng.choice([0.0, 5e-324, 1e-12 * rp, rng.uniform(0, 0.3) * rp, 10 * rp]))
        hw = {"link_radius": size(), "joint_radius": size(), "min_clearance": size() / 10}
        if rng.uniform() < 0.5:
            hw["u_joint_max_bend"] = rng.uniform(0.3, 1.5)
        text += "[hardware]\n" + "".join(f"{k} = {v!r}\n" for k, v in hw.items() if rng.uniform() < 0.8)
    return text


def test_every_accepted_design_compiles_with_three_dof_or_is_refused(tmp_path):
    rng = np.random.default_rng(25)
    tally = {"compiled": 0, "refused": 0}
    for _ in range(150):
        pose = None if rng.uniform() < 0.3 else (rng.uniform(-3.2, 3.2), rng.uniform(0, 1.5), rng.uniform(-3.2, 3.2))
        check_export(tmp_path, random_design(rng), pose, tally)
    print("random designs and poses:", tally)
    assert tally["compiled"] >= 40 and tally["refused"] >= 20, tally


def test_the_repros_compile_or_are_refused(tmp_path):
    """A zero link radius, rp = 1e-3, and a pose at the constraint singularity."""
    tally = {"compiled": 0, "refused": 0}
    mech = "[mechanism]\nrp = {0!r}\nrb = {1!r}\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = {2!r}\nl3 = {3!r}\n"
    check_export(tmp_path, mech.format(1.0, 0.8, 1.2, 1.3) + "[hardware]\nlink_radius = 0.0\njoint_radius = 0.0\n", None, tally)
    check_export(tmp_path, mech.format(1e-3, 0.8e-3, 1.2e-3, 1.3e-3), None, tally)
    check_export(tmp_path, mech.format(1e3, 0.8e3, 1.2e3, 1.3e3), None, tally)
    assert tally == {"compiled": 3, "refused": 0}
    r = export(os.path.join(EXAMPLES, "reference.toml"), tmp_path / "s.xml", (0.3, math.pi, 0.9))
    assert r.returncode == 2 and "is singular" in r.stderr and "det Q" in r.stderr, r.stderr


def test_poses_approaching_a_singularity_are_refused_or_have_full_rank(tmp_path):
    """Along random paths of xi_x that cross det Q = 0 or det M = 0 (found by bisection with
    uru3's own measures), poses ever closer to the wall: `uru3 eval` and the export agree (the
    export is refused exactly where eval says singular), and every exported one has welds of
    rank 12."""
    design_path = os.path.join(EXAMPLES, "reference.toml")
    design = uru3.Design.from_file(design_path)
    rng = np.random.default_rng(7)
    tally = {"compiled": 0, "refused": 0, "walls": 0}
    while tally["walls"] < 6:
        z, p = rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        xs = np.linspace(0.05, 3.1, 80)
        rec = [uru3.evaluate_pose(design, (z, x, p)) for x in xs]
        for a, b, ra, rb in zip(xs, xs[1:], rec, rec[1:]):
            if ra.status != "ok" or rb.status != "ok":
                continue
            which = "det_q" if np.sign(ra.det_q) != np.sign(rb.det_q) else "det_m" if np.sign(ra.det_m) != np.sign(rb.det_m) else None
            if which is None:
                continue
            sa = np.sign(getattr(ra, which))
            lo, hi = a, b
            for _ in range(60):
                mid = (lo + hi) / 2
                rm = uru3.evaluate_pose(design, (z, mid, p))
                if rm.det_q is None:
                    break
                lo, hi = (mid, hi) if np.sign(getattr(rm, which)) == sa else (lo, mid)
            tally["walls"] += 1
            for dx in [0.0, 1e-15, 1e-12, 1e-10, 1e-8, 1e-6, 1e-3]:
                pose = (z, lo - dx, p)
                e = uru3.evaluate_pose(design, pose)
                r = export(design_path, tmp_path / "w.xml", pose)
                if e.status == "ok":
                    assert r.returncode == 0, (pose, e.det_q, e.det_m, r.stderr)
                    m = mujoco.MjModel.from_xml_path(str(tmp_path / "w.xml"))
                    rank, residual, _ = weld_rank_and_residual(m)
                    assert (m.nv - rank, residual < 1e-12) == (3, True), (pose, e.det_q, rank)
                    tally["compiled"] += 1
                else:
                    assert r.returncode == 2 and "singular" in r.stderr, (pose, r.stderr)
                    tally["refused"] += 1
            break
    print("approaching singularities:", tally)
    assert tally["compiled"] >= 12 and tally["refused"] >= 6, tally


def far_path(design, rng, steps=40, margin=0.05):
    """A far pose and a singularity-free straight path to it from POSE0 (in (xi_z, xi_x, phi)):
    every point ok, in POSE0's working mode, |det Q|, |det M| and every limb measure at least
    `margin`; the actuated angles along it (unwrapped)."""
    e0 = uru3.evaluate_pose(design, POSE0)
    while True:
        pose = (rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 1.1), rng.uniform(-math.pi, math.pi))
        if max(abs(a - b) for a, b in zip(pose, POSE0)) < 0.8:
            continue
        path = []
        for s in np.linspace(0, 1, steps + 1):
            p = tuple(a + s * (b - a) for a, b in zip(POSE0, pose))
            e = uru3.evaluate_pose(design, p)
            if (
                e.status != "ok"
                or np.sign(e.det_q) != np.sign(e0.det_q)
                or np.sign(e.det_m) != np.sign(e0.det_m)
                or min(abs(e.det_q), abs(e.det_m), e.min_limb_measure) < margin
            ):
                break
            path.append(uru3.ik(design, p).actuated)
        else:
            return pose, np.unwrap(np.array(path), axis=0)


def test_the_simulated_model_settles_within_a_fraction_of_a_second(model):
    """Driven by `mj_step` along singularity-free paths to 10 far poses (the actuators' targets
    `uru3.ik`'s angles along the path, over 1 s), the platform reaches the commanded orientation
    to 1e-3 rad well within a second after the move ends, and stays there."""
    design, m = model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    move, after = 1.0, 0.6
    platform = m.body("platform").id
    times, finals, at_end = [], [], []
    t0 = time.time()
    for _ in range(10):
        pose, path = far_path(design, rng)
        target = np.array(uru3.ik(design, pose).rotation)
        mujoco.mj_resetData(m, d)
        n = len(path) - 1
        last_bad = 0.0
        err = None
        for _ in range(round((move + after) / m.opt.timestep)):
            s = min(d.time / move, 1.0) * n
            k = min(int(s), n - 1)
            d.ctrl[:] = path[k] + (s - k) * (path[k + 1] - path[k])
            mujoco.mj_step(m, d)
            assert d.time > 0, "the simulation diverged (MuJoCo reset it)"
            if d.time >= move:
                err = angle_between(target, d.xmat[platform].reshape(3, 3))
                if len(at_end) < len(times) + 1:
                    at_end.append(err)
                if err > 1e-3:
                    last_bad = d.time - move
        times.append(last_bad)
        finals.append(err)
    print(
        f"settling to 1e-3 rad after a 1 s move, 10 far poses: times {np.round(sorted(times), 3)} s, "
        f"error at the end of the move max {max(at_end):.2e}, {after} s after max {max(finals):.2e} rad "
        f"({time.time() - t0:.1f} s wall)"
    )
    assert max(times) < 0.5, times
    assert max(finals) < 1e-4, finals


def test_each_servo_is_tuned_to_the_inertia_mujoco_computes(model):
    """The gains follow the inertia each actuator drives: kp = 50² and kv = 2·50 times the
    diagonal of MuJoCo's own mass matrix (armature included) reduced to the actuated hinges
    through the weld Jacobian's null space at qpos0 (an independent route to uru3's kinetic
    energy of the bodies)."""
    _, m = model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    act = [m.joint(f"limb{i}_theta1").dofadr[0] for i in (1, 2, 3)]
    passive = [k for k in range(m.nv) if k not in act]
    jac = d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)
    g = np.zeros((m.nv, 3))
    g[act] = np.eye(3)
    g[passive] = -np.linalg.solve(jac[:, passive], jac[:, act])
    full = np.zeros((m.nv, m.nv))
    for k in range(m.nv):
        e, r = np.zeros(m.nv), np.zeros(m.nv)
        e[k] = 1.0
        mujoco.mj_mulM(m, d, r, e)
        full[:, k] = r
    driven = np.diag(g.T @ full @ g)
    kp = m.actuator_gainprm[:, 0]
    kv = -m.actuator_biasprm[:, 2]
    assert np.allclose(kp, 50.0**2 * driven, rtol=1e-9, atol=0), (kp, driven)
    assert np.allclose(kv, 2 * 50.0 * driven, rtol=1e-9, atol=0), (kv, driven)
    assert np.allclose(-m.actuator_biasprm[:, 1], kp, rtol=0, atol=0)
