#!/usr/bin/env python3
"""The numba peer of `uru3 bench`: the normalised uncompensatable-error index
ΔEmax/(rp·Δθ̄) with det Q and det M (docs/CONVENTIONS.md §1, §3, §4), one pose at a time in a
loop that numba compiles to machine code, the way a competent Python user would write a fast
kernel. It is the yardstick bench/compare.py runs side by side with uru3 (and NumPy,
bench/index_numpy.py) on the same poses and design.

    python3 bench/numba_index.py DESIGN.toml POSES.csv [REPEAT] [--kernel fast|plain] [--parallel]
    NUMBA_NUM_THREADS=2 python3 bench/numba_index.py DESIGN.toml POSES.csv 5 --parallel

DESIGN.toml: its [mechanism] table (rp, rb, psi, zeta, l2, l3, elbow; lengths in the design's
unit, angles in rad). POSES.csv: the header xi_z,xi_x,phi and one pose a row (rad, paper
eq. 1: R = Rz(xi_z)·Rx(xi_x)·Rz(phi)). Prints one JSON object: poses, ok (rows whose pose is
reachable and not singular), seconds (the best of REPEAT timed evaluations, default 3; reading
the CSV and compiling excluded: one untimed call on the first 1000 poses compiles, one untimed
call on all of them warms up), mean_seconds, poses_per_second (from the best), checksum (the
sum of the index over the ok rows: the same sum `uru3 bench` and `uru3 eval --poses` give),
threads, kernel. `--out FILE` also writes every row's `index,det_q,det_m,ok` as CSV (17
significant digits; index, det Q and det M are 0 where not ok), for comparing row by row.

The arithmetic is the closed form of CONVENTIONS §3–§4 in the batch kernel's arrangement
(crates/uru3/src/eval/kernel.rs): per limb, w5 = R·w5(home), c = w1 × w5, cos = w1·w5,
|d|² = rhoP² + rhoB² + 2·rhoB·rhoP·cos, one division for both 1/|c| and 1/|d|², then
J3's t = a/|d| and s = b/|d|, and k2, k3 in closed form (k1 = rhoB, k4 = rhoP); then the
cofactors of Q, det M and the worst case over the 4 sign patterns. The decisions are the
kernel's: a limb is singular when |w1 × w5| < 1e-9 (or not finite), unreachable when
|d|² > (l2 + l3)², |d|² < (l2 − l3)² or |d|² = 0; the pose is singular when |det Q| or |det M|
is below 1e-10; a pose with a non-finite angle is not ok.

Kernels (both with fastmath off, so no FMA contraction or reassociation, and
error_model="numpy", so that a division by zero gives inf/NaN instead of a checked branch):
  fast  : poses in blocks of 512; sine and cosine computed in the loop itself (Cody–Waite
          reduction by π/2 in three parts, then the fdlibm minimax polynomials on
          [−π/4, π/4]), so that LLVM can vectorise the whole pose; a block holding an angle of
          magnitude above 1e5 or a non-finite one is computed with libm instead.
  plain : the same loop calling libm's sin and cos (math.sin, math.cos).
--parallel compiles with parallel=True and splits the blocks (fast) or poses (plain) over
NUMBA_NUM_THREADS threads with prange.
"""
import argparse
import json
import math
import sys
import time
import tomllib

import numba
import numpy as np
from numba import njit, prange

LIMB_TOL = 1e-9  # uru3::kinematics::ik::LIMB_SINGULAR_TOLERANCE
DET_TOL = 1e-10  # uru3::accuracy::error_model::DETERMINANT_SINGULAR_TOLERANCE
BLOCK = 512
FAST_LIMIT = 1e5  # |angle| beyond which the in-loop reduction by π/2 is not trusted

# π/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_3): each has its low bits zero, so
# k·part is exact for the |k| < 2^20 that |angle| ≤ 1e5 gives.
PIO2_1 = 1.57079632673412561417e+00
PIO2_2 = 6.07710050630396597660e-11
PIO2_3 = 2.02226624871116645580e-21
TWO_OVER_PI = 6.36619772367581382433e-01
# fdlibm __kernel_sin and __kernel_cos on [−π/4, π/4].
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11

JIT = dict(fastmath=False, error_model="numpy", cache=False)


def load_design(path):
    """(rp, rb, psi, zeta, l2, l3, elbow) from a design file's [mechanism] table."""
    with open(path, "rb") as f:
        m = tomllib.load(f)["mechanism"]
    elbow = [float(e) for e in m.get("elbow", [1, 1, 1])]
    if len(elbow) != 3 or any(e not in (1.0, -1.0) for e in elbow):
        sys.exit(f"numba_index.py: {path}: elbow must be three of +1 / -1, not {m.get('elbow')}")
    return float(m["rp"]), float(m["rb"]), float(m["psi"]), float(m["zeta"]), \
        float(m["l2"]), float(m["l3"]), elbow


def design_constants(d):
    """The per-design constants as one flat tuple of floats, in the order `_limb` reads them:
    per limb (w1, w5 at home, elbow) = 7 numbers, then rp, rhoB, rhoP, l2, l3. A tuple, not an
    array: its values are passed by value, so the compiler knows the output arrays cannot
    alias them and keeps them in registers (with an array it must allow for aliasing, and
    the loop does not vectorise)."""
    rp, rb, psi, zeta, l2, l3, elbow = d
    out = []
    for i in range(3):
        lam = 2.0 * math.pi * i / 3.0
        out += [-math.cos(psi) * math.cos(lam), -math.cos(psi) * math.sin(lam), math.sin(psi),
                math.cos(zeta) * math.cos(lam), math.cos(zeta) * math.sin(lam), math.sin(zeta),
                elbow[i]]
    out += [rp, rb / math.cos(psi), rp / math.cos(zeta), l2, l3]
    return tuple(float(v) for v in out)


@njit(inline="always", **JIT)
def _sincos(a):
    """(sin a, cos a) for |a| ≤ FAST_LIMIT, within a few ulp of libm."""
    k = np.floor(a * TWO_OVER_PI + 0.5)
    r = ((a - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    # Quadrant k mod 4: odd quadrants swap sine and cosine; 2, 3 negate the sine, 1, 2 the
    # cosine. One-level selects, so that the loop stays branch-free.
    q = int(k)
    odd = (q & 1) == 1
    a_s = c if odd else s
    a_c = s if odd else c
    sa = -a_s if (q & 2) == 2 else a_s
    ca = -a_c if ((q + 1) & 2) == 2 else a_c
    return sa, ca


@njit(inline="always", **JIT)
def _limb(b, r00, r01, r02, r10, r11, r12, r20, r21, r22, K):
    """Limb with constants at K[b:b + 7] at rotation R (rows r..): its w2 = n, its row
    m = w2 × w5 of M, its K = Σ|k| and whether it is regular and reaches (CONVENTIONS §3, §4)."""
    rho_b, rho_p, l2, l3 = K[22], K[23], K[24], K[25]
    w1x, w1y, w1z = K[b], K[b + 1], K[b + 2]
    qx, qy, qz, e = K[b + 3], K[b + 4], K[b + 5], K[b + 6]
    # w5 = R·w5(home)
    wx = r00 * qx + r01 * qy + r02 * qz
    wy = r10 * qx + r11 * qy + r12 * qz
    wz = r20 * qx + r21 * qy + r22 * qz
    # c = w1 × w5, |c| the limb measure
    cxv = w1y * wz - w1z * wy
    cyv = w1z * wx - w1x * wz
    czv = w1x * wy - w1y * wx
    meas = math.sqrt(cxv * cxv + cyv * cyv + czv * czv)
    cos = w1x * wx + w1y * wy + w1z * wz
    # |d|² with d = U2 − U1, U1 = −rhoB·w1, U2 = rhoP·w5
    rbrp = rho_b * rho_p
    dd = (rho_p * rho_p + rho_b * rho_b) + (2.0 * rho_b * rho_p) * cos
    # One division for 1/|c| and 1/|d|².
    inv = 1.0 / (meas * dd)
    inv_meas = dd * inv
    inv_dd = meas * inv
    # Bitwise, not short-circuit, logic: no branches in the loop. NaN fails every comparison.
    regular = (meas >= LIMB_TOL) & (meas < math.inf)
    reaches = (dd <= (l2 + l3) * (l2 + l3)) & (dd >= (l2 - l3) * (l2 - l3)) & (dd != 0.0)
    nx, ny, nz = cxv * inv_meas, cyv * inv_meas, czv * inv_meas
    mx = ny * wz - nz * wy
    my = nz * wx - nx * wz
    mz = nx * wy - ny * wx
    # J3 = U1 + t·d + e·s·(n × d) (CONVENTIONS §3), t = a/|d|, s = b/|d|.
    t = (l2 * l2 - l3 * l3 + dd) * 0.5 * inv_dd
    s2 = l2 * l2 * inv_dd - t * t
    s = math.sqrt(s2 if s2 > 0.0 else 0.0)
    # k2·l2 = n·(U1 × J3), k3·l3 = n·(J3 × U2), with n·(U1 × U2) = −rhoB·rhoP·|c| (§4).
    area = -(rbrp * meas)
    d_u1 = -(rbrp * cos) - rho_b * rho_b
    d_u2 = rho_p * rho_p + rbrp * cos
    es = e * s
    k2 = (t * area + es * d_u1) * (1.0 / l2)
    k3 = ((1.0 - t) * area - es * d_u2) * (1.0 / l3)
    ksum = (rho_b + rho_p) + abs(k2) + abs(k3)
    return nx, ny, nz, mx, my, mz, ksum, regular & reaches


@njit(inline="always", **JIT)
def _norm2(x, y, z):
    return x * x + y * y + z * z


@njit(inline="always", **JIT)
def _pose(sz, cz, sx, cx, sp, cp, K):
    """(index, det Q, det M, ok) of one pose from the sines and cosines of xi_z, xi_x, phi;
    K the design constants (`design_constants`)."""
    rp = K[21]
    # R = Rz(xi_z) Rx(xi_x) Rz(phi), rows (CONVENTIONS §1).
    r00 = cz * cp - sz * cx * sp
    r01 = -(cz * sp) - sz * cx * cp
    r02 = sz * sx
    r10 = sz * cp + cz * cx * sp
    r11 = -(sz * sp) + cz * cx * cp
    r12 = -(cz * sx)
    r20 = sx * sp
    r21 = sx * cp
    r22 = cx
    n0x, n0y, n0z, m0x, m0y, m0z, k0, g0 = _limb(0, r00, r01, r02, r10, r11, r12, r20, r21, r22, K)
    n1x, n1y, n1z, m1x, m1y, m1z, k1, g1 = _limb(7, r00, r01, r02, r10, r11, r12, r20, r21, r22, K)
    n2x, n2y, n2z, m2x, m2y, m2z, k2, g2 = _limb(14, r00, r01, r02, r10, r11, r12, r20, r21, r22, K)
    # Cofactor columns of Q = [w21 w22 w23]: Q^{-T} = [c0 c1 c2] / det Q.
    c0x = n1y * n2z - n1z * n2y
    c0y = n1z * n2x - n1x * n2z
    c0z = n1x * n2y - n1y * n2x
    c1x = n2y * n0z - n2z * n0y
    c1y = n2z * n0x - n2x * n0z
    c1z = n2x * n0y - n2y * n0x
    c2x = n0y * n1z - n0z * n1y
    c2y = n0z * n1x - n0x * n1z
    c2z = n0x * n1y - n0y * n1x
    det_q = n0x * c0x + n0y * c0y + n0z * c0z
    det_m = (m0x * (m1y * m2z - m1z * m2y) + m0y * (m1z * m2x - m1x * m2z)
             + m0z * (m1x * m2y - m1y * m2x))
    ok = g0 & g1 & g2 & (abs(det_q) >= DET_TOL) & (abs(det_m) >= DET_TOL)
    # max over s ∈ {±1}³ of |Σ s_i K_i c_i|, s and −s alike: 4 patterns.
    ax, ay, az = k0 * c0x, k0 * c0y, k0 * c0z
    bx, by, bz = k1 * c1x, k1 * c1y, k1 * c1z
    dx, dy, dz = k2 * c2x, k2 * c2y, k2 * c2z
    worst = _norm2(ax + bx + dx, ay + by + dy, az + bz + dz)
    v = _norm2(ax + bx - dx, ay + by - dy, az + bz - dz)
    worst = v if v > worst else worst
    v = _norm2(ax - bx + dx, ay - by + dy, az - bz + dz)
    worst = v if v > worst else worst
    v = _norm2(ax - bx - dx, ay - by - dy, az - bz - dz)
    worst = v if v > worst else worst
    index = math.sqrt(worst) * ((1.0 / rp) / abs(det_q))
    return index, det_q, det_m, ok


@njit(inline="always", **JIT)
def _one_libm(j, z, x, p, K, idx, dq, dm, ok):
    if math.isfinite(z[j]) and math.isfinite(x[j]) and math.isfinite(p[j]):
        i, q, mm, good = _pose(math.sin(z[j]), math.cos(z[j]), math.sin(x[j]), math.cos(x[j]),
                               math.sin(p[j]), math.cos(p[j]), K)
    else:
        i, q, mm, good = 0.0, 0.0, 0.0, False
    idx[j] = i if good else 0.0
    dq[j] = q if good else 0.0
    dm[j] = mm if good else 0.0
    ok[j] = good


@njit(inline="always", **JIT)
def _tame(z, x, p):
    """Whether every angle is finite and at most FAST_LIMIT in magnitude (NaN fails)."""
    tame = True
    for j in range(z.shape[0]):
        tame &= (abs(z[j]) <= FAST_LIMIT) & (abs(x[j]) <= FAST_LIMIT) & (abs(p[j]) <= FAST_LIMIT)
    return tame


@njit(inline="always", **JIT)
def _fast_loop(z, x, p, K, idx, dq, dm, ok):
    """The in-loop sine and cosine over whole (sliced) arrays, index from 0: the form LLVM
    vectorises."""
    for j in range(z.shape[0]):
        sz, cz = _sincos(z[j])
        sx, cx = _sincos(x[j])
        sp, cp = _sincos(p[j])
        i, q, mm, good = _pose(sz, cz, sx, cx, sp, cp, K)
        idx[j] = i if good else 0.0
        dq[j] = q if good else 0.0
        dm[j] = mm if good else 0.0
        ok[j] = good


@njit(inline="always", **JIT)
def _block_fast(b, z, x, p, K, idx, dq, dm, ok):
    lo = b * BLOCK
    hi = min(lo + BLOCK, z.shape[0])
    zz, xx, pp = z[lo:hi], x[lo:hi], p[lo:hi]
    if _tame(zz, xx, pp):
        _fast_loop(zz, xx, pp, K, idx[lo:hi], dq[lo:hi], dm[lo:hi], ok[lo:hi])
    else:
        for j in range(lo, hi):
            _one_libm(j, z, x, p, K, idx, dq, dm, ok)


@njit(**JIT)
def plain_serial(z, x, p, K, idx, dq, dm, ok):
    for j in range(z.shape[0]):
        _one_libm(j, z, x, p, K, idx, dq, dm, ok)


@njit(parallel=True, **JIT)
def plain_parallel(z, x, p, K, idx, dq, dm, ok):
    for j in prange(z.shape[0]):
        _one_libm(j, z, x, p, K, idx, dq, dm, ok)


@njit(**JIT)
def fast_serial(z, x, p, K, idx, dq, dm, ok):
    for b in range((z.shape[0] + BLOCK - 1) // BLOCK):
        _block_fast(b, z, x, p, K, idx, dq, dm, ok)


@njit(parallel=True, **JIT)
def fast_parallel(z, x, p, K, idx, dq, dm, ok):
    for b in prange((z.shape[0] + BLOCK - 1) // BLOCK):
        _block_fast(b, z, x, p, K, idx, dq, dm, ok)


KERNELS = {("fast", False): fast_serial, ("fast", True): fast_parallel,
           ("plain", False): plain_serial, ("plain", True): plain_parallel}


def read_poses(path):
    """The xi_z, xi_x, phi columns of a pose CSV (rad), as contiguous float64 arrays."""
    with open(path) as f:
        header = [h.strip() for h in f.readline().split(",")]
    cols = [header.index(k) for k in ("xi_z", "xi_x", "phi")]
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
    return tuple(np.ascontiguousarray(a[:, c]) for c in cols)


def evaluate(kernel, z, x, p, K):
    n = z.shape[0]
    idx, dq, dm = np.empty(n), np.empty(n), np.empty(n)
    ok = np.empty(n, dtype=np.bool_)
    kernel(z, x, p, K, idx, dq, dm, ok)
    return idx, dq, dm, ok


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("design")
    ap.add_argument("poses")
    ap.add_argument("repeat", nargs="?", type=int, default=3)
    ap.add_argument("--kernel", choices=("fast", "plain"), default="fast")
    ap.add_argument("--parallel", action="store_true")
    ap.add_argument("--out", help="write index,det_q,det_m,ok of every row to this CSV")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error("REPEAT must be at least 1")
    K = design_constants(load_design(a.design))
    z, x, p = read_poses(a.poses)
    kernel = KERNELS[(a.kernel, a.parallel)]
    # Compile, then warm up (neither timed).
    evaluate(kernel, z[:1000], x[:1000], p[:1000], K)
    evaluate(kernel, z, x, p, K)
    times = []
    for _ in range(a.repeat):
        t = time.perf_counter()
        idx, dq, dm, ok = evaluate(kernel, z, x, p, K)
        times.append(time.perf_counter() - t)
    best = min(times)
    if a.out:
        with open(a.out, "w") as f:
            f.write("index,det_q,det_m,ok\n")
            for row in zip(idx.tolist(), dq.tolist(), dm.tolist(), ok.tolist()):
                f.write(f"{row[0]:.17g},{row[1]:.17g},{row[2]:.17g},{int(row[3])}\n")
    print(json.dumps({
        "poses": int(z.shape[0]), "ok": int(ok.sum()), "seconds": best,
        "mean_seconds": sum(times) / len(times),
        "poses_per_second": z.shape[0] / best if best > 0 else math.inf,
        "checksum": float(idx[ok].sum()),
        "threads": numba.get_num_threads() if a.parallel else 1, "kernel": a.kernel}))


if __name__ == "__main__":
    main()
