#!/usr/bin/env python3
"""uru3 from Python in one page: load a saved design, evaluate its workspace on a grid, map the
uncompensatable-error index and det M, look at one pose in full, and run a small design.

    pip install ./crates/uru3-py matplotlib
    python3 examples/python/quickstart.py            # writes out/quickstart.png (git-ignored)

Poses are Z-X-Z angles (xi_z, xi_x, phi) in rad (CONVENTIONS §1): the maps are polar, xi_z the angle and
xi_x the radius, at the saved field's redundant rotation phi(xi_x, xi_z).
"""
import argparse
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
import numpy as np  # noqa: E402

import uru3  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = os.path.dirname(HERE)
# The map goes under the repository's out/ (git-ignored), never over a tracked file: the picture
# in the README (examples/python/quickstart.png) is written only when asked for with --out.
DEFAULT_OUT = os.path.join(os.path.dirname(EXAMPLES), "out", "quickstart.png")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--design", default=os.path.join(EXAMPLES, "optimum.toml"))
    ap.add_argument("--out", default=DEFAULT_OUT, help="the PNG written (default out/quickstart.png)")
    ap.add_argument("--budget", type=int, default=60, help="the small design's budget")
    a = ap.parse_args()

    # 1. A saved design: mechanism, workspace and the redundant-rotation field.
    d = uru3.Design.from_file(a.design)
    print(d)

    # 2. Its workspace on a 60 x 181 grid (the poses of `uru3 eval --grid 60x181`), evaluated by
    #    the vector kernel on all cores: one call, NumPy arrays out.
    n_x, n_z = 60, 181
    poses = d.grid(n_x, n_z)
    out = uru3.evaluate(d, poses)
    ok = out["status"] == uru3.OK
    print(f"{len(poses)} poses: {ok.sum()} ok, max index {np.nanmax(out['error_index']):.2f}, "
          f"least |det M| {np.nanmin(np.abs(out['det_m'])):.3f}")

    # 3. The maps: polar, xi_z the angle, xi_x the radius (the grid's first azimuth repeated at
    #    2π to close the circle); the index on a log scale, det M on one centred at zero (its sign
    #    is the working mode's: one sign over the map means no singularity crossed).
    def closed(v):
        v = v.reshape(n_x, n_z)
        return np.concatenate([v, v[:, :1]], axis=1)

    xi_z = closed(poses[:, 0])
    xi_z[:, -1] += 2 * math.pi
    xi_x = np.degrees(closed(poses[:, 1]))
    fig, axes = plt.subplots(1, 2, subplot_kw={"projection": "polar"}, figsize=(10, 4.8))
    lim = np.nanmax(np.abs(out["det_m"]))
    for ax, key, label, cmap, norm in [
        (axes[0], "error_index", "ΔEmax / (rp·Δθ̄)", "viridis", LogNorm()),
        (axes[1], "det_m", "det M", "coolwarm", Normalize(-lim, lim)),
    ]:
        m = ax.pcolormesh(xi_z, xi_x, closed(out[key]), shading="gouraud", cmap=cmap, norm=norm)
        ax.set_title(label, pad=14)
        ax.set_rlabel_position(22.5)
        ax.tick_params(labelsize=8)
        fig.colorbar(m, ax=ax, shrink=0.8, pad=0.1)
    fig.suptitle(
        f"{os.path.basename(a.design)}: rb/rp = {d.mechanism.rb:.3f}, psi = {d.mechanism.psi:.3f} rad, "
        f"l2/rp = {d.mechanism.l2:.3f}; radius xi_x (deg) up to {math.degrees(d.xi_x_max):.1f}",
        fontsize=10,
        y=0.99,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")

    # 4. One pose in full: the object `uru3 eval --pose ... --json` prints.
    pose = tuple(float(v) for v in poses[n_z * (n_x // 2) + 30])
    r = uru3.evaluate_pose(d, pose)
    print(f"at {tuple(round(x, 4) for x in pose)}: status {r.status}, index {r.error_index:.3f}, "
          f"limb 1 joint angles {[round(t, 4) for t in r.limbs[0].theta]}")

    # 5. A small design (the paper's case at a lower inclination and a small budget), with a
    #    progress callback; the same seed gives the CLI's summary and design.toml.
    def progress(stage, done, total, best):
        if total == 0:
            print(f"  {stage}")

    res = uru3.design(xi_x_max=0.8, seed=1, budget=a.budget, progress=progress)
    print(res.summary.verdict)
    if res.design is not None:
        print(res.design.mechanism, f"max index {res.summary.max_error_index:.3f}")


if __name__ == "__main__":
    main()
