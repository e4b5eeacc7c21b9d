#!/usr/bin/env python3
"""Vectorised NumPy implementation of the normalised index with det Q and det M (CONVENTIONS §1, §3, §4
closed form), the yardstick of issue 5's single-thread target, and an independent check of
`uru3 bench`'s checksum (the sum of error_index over the rows whose status is ok).

    python3 bench/index_numpy.py DESIGN.toml POSES.csv [REPEAT]

Prints one JSON object: poses, ok, seconds (best of REPEAT evaluations, CSV reading excluded),
poses_per_second, checksum. Written from docs/CONVENTIONS.md, not from the Rust kernel's code.
"""
import json
import sys
import time
import tomllib

import numpy as np

LIMB_TOL = 1e-9   # limb singular below this |w1 x w5| (crate::ik::LIMB_SINGULAR_TOLERANCE)
DET_TOL = 1e-10   # |det Q| or |det M| below this is singular (error_model)


def design(path):
    with open(path, "rb") as f:
        m = tomllib.load(f)["mechanism"]
    elbow = m.get("elbow", [1, 1, 1])
    return m["rp"], m["rb"], m["psi"], m["zeta"], m["l2"], m["l3"], np.array(elbow, float)


def index(d, z, x, p):
    rp, rb, psi, zeta, l2, l3, elbow = d
    lam = 2 * np.pi * np.arange(3) / 3
    w1 = np.stack([-np.cos(psi) * np.cos(lam), -np.cos(psi) * np.sin(lam), np.full(3, np.sin(psi))], 1)
    w5p = np.stack([np.cos(zeta) * np.cos(lam), np.cos(zeta) * np.sin(lam), np.full(3, np.sin(zeta))], 1)
    rho_b, rho_p = rb / np.cos(psi), rp / np.cos(zeta)
    sz, cz, sx, cx, sp, cp = np.sin(z), np.cos(z), np.sin(x), np.cos(x), np.sin(p), np.cos(p)
    # R = Rz(z) Rx(x) Rz(p), shape (n, 3, 3)
    R = np.empty((len(z), 3, 3))
    R[:, 0, 0] = cz * cp - sz * cx * sp; R[:, 0, 1] = -cz * sp - sz * cx * cp; R[:, 0, 2] = sz * sx
    R[:, 1, 0] = sz * cp + cz * cx * sp; R[:, 1, 1] = -sz * sp + cz * cx * cp; R[:, 1, 2] = -cz * sx
    R[:, 2, 0] = sx * sp; R[:, 2, 1] = sx * cp; R[:, 2, 2] = cx
    ok = np.ones(len(z), bool)
    w2s, w5s, K = [], [], []
    for i in range(3):
        w5 = R @ w5p[i]
        c = np.cross(w1[i], w5)
        meas = np.linalg.norm(c, axis=1)
        ok &= meas >= LIMB_TOL
        w2 = c / meas[:, None]
        u1 = -rho_b * w1[i]
        u2 = rho_p * w5
        dv = u2 - u1
        dd = np.einsum("ij,ij->i", dv, dv)
        ok &= (dd <= (l2 + l3) ** 2) & (dd >= (l2 - l3) ** 2) & (dd > 0)
        dist = np.sqrt(dd)
        a = (l2 * l2 - l3 * l3 + dd) / (2 * dist)
        b = np.sqrt(np.maximum(l2 * l2 - a * a, 0))
        j3 = u1 + (a / dist)[:, None] * dv + (elbow[i] * b / dist)[:, None] * np.cross(w2, dv)
        k2 = np.einsum("ij,ij->i", w2, np.cross(u1, j3)) / l2
        k3 = np.einsum("ij,ij->i", w2, np.cross(j3, u2)) / l3
        w2s.append(w2); w5s.append(w5); K.append(rho_b + rho_p + np.abs(k2) + np.abs(k3))
    c0, c1, c2 = np.cross(w2s[1], w2s[2]), np.cross(w2s[2], w2s[0]), np.cross(w2s[0], w2s[1])
    det_q = np.einsum("ij,ij->i", w2s[0], c0)
    m = [np.cross(w2s[i], w5s[i]) for i in range(3)]
    det_m = np.einsum("ij,ij->i", m[0], np.cross(m[1], m[2]))
    ok &= (np.abs(det_q) >= DET_TOL) & (np.abs(det_m) >= DET_TOL)
    a, b, dd = K[0][:, None] * c0, K[1][:, None] * c1, K[2][:, None] * c2
    worst = np.zeros(len(z))
    for sb in (1, -1):
        for sd in (1, -1):
            v = a + sb * b + sd * dd
            worst = np.maximum(worst, np.einsum("ij,ij->i", v, v))
    return np.sqrt(worst) / (rp * np.abs(det_q)), det_q, det_m, ok


def main():
    d = design(sys.argv[1])
    poses = np.genfromtxt(sys.argv[2], delimiter=",", names=True)
    z, x, p = (np.ascontiguousarray(poses[k], float) for k in ("xi_z", "xi_x", "phi"))
    repeat = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    best = float("inf")
    with np.errstate(all="ignore"):
        for _ in range(repeat):
            t = time.perf_counter()
            idx, dq, dm, ok = index(d, z, x, p)
            best = min(best, time.perf_counter() - t)
    print(json.dumps({"poses": len(z), "ok": int(ok.sum()), "seconds": best,
                      "poses_per_second": len(z) / best, "checksum": float(idx[ok].sum())}))


if __name__ == "__main__":
    main()
