#!/usr/bin/env python3
"""Side-by-side speed of the normalised index (docs/CONVENTIONS.md §1, §3, §4) on this machine,
in one run: NumPy (bench/index_numpy.py), the numba per-pose loop of bench/numba_index.py
(--kernel fast and plain, 1 thread and NUMBA_NUM_THREADS=2 --parallel; skipped, with a line
saying so, when numba is not importable) and `uru3 bench` (1 and 2 threads), on the same poses
and design, in interleaved rounds.

    python3 bench/compare.py                 # 10^6 poses, 3 rounds, builds uru3 if needed

Needs only the standard library itself (NumPy and numba only for their own rows). Prints the CPU
model and flags, the measured peak (crates/uru3/examples/peak_flops.rs), a Markdown table of the
medians over the rounds (M poses/s; each run's figure is its best of --repeat evaluations), the
ratios to the numba fast loop (to NumPy without numba), and whether the checksums (sum of the
index over the ok rows) agree to 1e-9 relative; writes every run's raw JSON to --json-out.
Exit status: 0, or 1 when a run failed or the checksums disagree.

Idle cores: before each run it samples /proc/stat (0.5 s) and waits, up to --idle-wait seconds,
until the other processes use less than --idle-busy of the machine; then it runs anyway, warns
on stderr and records it. During each run it also records the CPU time the rest of the machine
used (all cores' busy time less the run's own), as `foreign_cores` (cores' worth, 0 = idle).
"""
import argparse
import json
import math
import os
import platform
import random
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHECKSUM_RTOL = 1e-9
# One BLAS thread for NumPy's "1 thread" row.
ONE_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def write_poses(path, n, seed):
    """PERFORMANCE.md's gen_poses.py: xi_z in [0, 2pi), xi_x in [0, 1.3], phi in [-pi, pi), six
    decimals, random.seed(seed) (rad)."""
    rng = random.Random(seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w") as f:
        f.write("xi_z,xi_x,phi\n")
        for _ in range(n):
            z = rng.uniform(0.0, 2.0 * math.pi)
            x = rng.uniform(0.0, 1.3)
            p = rng.uniform(-math.pi, math.pi)
            f.write(f"{z:.6f},{x:.6f},{p:.6f}\n")
    tmp.replace(path)


def cpu_times():
    """(busy, total) jiffies of all cores from /proc/stat (steal counts as busy: not ours)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    idle = v[3] + (v[4] if len(v) > 4 else 0)
    total = sum(v[:8])
    return total - idle, total


def busy_fraction(seconds=0.5):
    """The fraction of all cores busy over a short sample (0 idle, 1 every core busy)."""
    b0, t0 = cpu_times()
    time.sleep(seconds)
    b1, t1 = cpu_times()
    return (b1 - b0) / (t1 - t0) if t1 > t0 else 0.0


def wait_idle(limit, wait_s, label):
    """Wait up to wait_s for the cores to be idle (busy fraction < limit); the record."""
    t0 = time.monotonic()
    busy = busy_fraction()
    while busy >= limit and time.monotonic() - t0 < wait_s:
        busy = busy_fraction()
    rec = {"busy_before": round(busy, 3), "loadavg": os.getloadavg()[0],
           "waited_s": round(time.monotonic() - t0, 1), "idle": busy < limit}
    if not rec["idle"]:
        print(f"warning: {label}: cores {100 * busy:.0f}% busy (load {rec['loadavg']:.2f}) "
              f"after waiting {rec['waited_s']} s; measured anyway", file=sys.stderr)
    return rec


def run_json(cmd, env_extra):
    """Run cmd (its last stdout line, or all of it, is one JSON object); the object, the wall
    time and the foreign load during it (cores' worth of CPU used by other processes)."""
    env = dict(os.environ, **env_extra)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    b0, t0 = cpu_times()
    w0 = time.monotonic()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.monotonic() - w0
    b1, t1 = cpu_times()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    busy_s = (b1 - b0) / os.sysconf("SC_CLK_TCK")
    foreign = max(0.0, (busy_s - own) / wall) if wall > 0 else 0.0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}: status {p.returncode}: "
                           f"{p.stderr.strip()[-500:]}")
    text = p.stdout.strip()
    try:
        obj = json.loads(text)
    except json.JSONDecodeError:
        obj = json.loads(text.splitlines()[-1])
    return obj, wall, foreign


def importable(python, module):
    return subprocess.run([python, "-c", f"import {module}"], capture_output=True).returncode == 0


def cargo_build(args):
    """cargo build --release ARGS from the repository root; the target directory."""
    cargo = shutil.which("cargo")
    if cargo is None:
        return None
    if subprocess.run([cargo, "build", "--release", "--quiet", *args], cwd=ROOT).returncode:
        sys.exit(f"compare.py: cargo build --release {' '.join(args)} failed")
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def cpu_info():
    model, flags = platform.processor() or "unknown", []
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                k, _, v = line.partition(":")
                if k.strip() == "model name" and model in ("unknown", "x86_64", ""):
                    model = v.strip()
                if k.strip() == "flags":
                    flags = v.split()
                    break
    except OSError:
        pass
    keep = [f for f in flags if f in ("sse2", "avx", "avx2", "fma", "hypervisor")
            or f.startswith("avx512")]
    return {"model": model, "cores": os.cpu_count(), "flags": keep}


def rate(name, obj):
    """A run's figure (poses/s): the best of its evaluations (an old `uru3 bench` without
    best_poses_per_second: its mean)."""
    if name.startswith("uru3"):
        return obj.get("best_poses_per_second", obj["poses_per_second"])
    return obj["poses"] / obj["seconds"]


def fmt_rate(x):
    return "–" if x is None else f"{x / 1e6:.2f}"


def fmt_ratio(a, b):
    return "–" if a is None or b is None or b == 0 else f"{a / b:.2f}×"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--design", type=Path, default=ROOT / "examples/reference.toml")
    ap.add_argument("--poses", type=Path, help="pose CSV (default: written, fixed seed)")
    ap.add_argument("--n", type=int, default=1_000_000, help="poses to write (default 10^6)")
    ap.add_argument("--seed", type=int, default=5, help="seed of the written poses")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=5, help="evaluations per run (best taken)")
    ap.add_argument("--numpy-repeat", type=int, default=3)
    ap.add_argument("--uru3", action="append", metavar="[LABEL=]PATH",
                    help="uru3 binary (repeatable, e.g. before=/tmp/uru3 after=target/release/uru3;"
                         " default: cargo build --release -p uru3-cli)")
    ap.add_argument("--peer", type=Path, default=ROOT / "bench/numba_index.py",
                    help="the numba peer (default: bench/numba_index.py)")
    ap.add_argument("--python", default=sys.executable, help="interpreter for NumPy and numba")
    ap.add_argument("--no-numpy", action="store_true")
    ap.add_argument("--no-peak", action="store_true", help="skip the peak-flops program")
    ap.add_argument("--idle-busy", type=float, default=0.10,
                    help="idle means other processes use less than this fraction of all cores")
    ap.add_argument("--idle-wait", type=float, default=20.0,
                    help="seconds to wait for idle cores before each run (then run and warn)")
    ap.add_argument("--json-out", type=Path, default=None,
                    help="raw results (default: TARGET/bench/compare.json)")
    a = ap.parse_args(argv)
    for k in ("n", "rounds", "repeat", "numpy_repeat"):
        if getattr(a, k) < 1:
            ap.error(f"--{k.replace('_', '-')} must be at least 1")

    cpu = cpu_info()
    cores = cpu["cores"] or 1
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    binaries = []
    for spec in a.uru3 or []:
        label, _, path = spec.rpartition("=")
        binaries.append((label or Path(path).name, Path(path)))
    if not binaries:
        target = cargo_build(["-p", "uru3-cli"]) or target
        binaries = [("uru3", target / "release/uru3")]
    for label, path in binaries:
        if not path.is_file():
            sys.exit(f"compare.py: --uru3 {label}: no file {path}")

    poses = a.poses or target / f"bench/poses-{a.n}-seed{a.seed}.csv"
    if not poses.exists():
        print(f"writing {a.n} poses to {poses} (seed {a.seed})", file=sys.stderr)
        write_poses(poses, a.n, a.seed)

    peak = None
    if not a.no_peak:
        t = cargo_build(["-p", "uru3", "--example", "peak_flops"])
        if t is None:
            print("peak flops: skipped (no cargo)")
        else:
            wait_idle(a.idle_busy, a.idle_wait, "peak_flops")
            peak, _, _ = run_json([t / "release/examples/peak_flops", "--json"], {})

    # The configurations: (name, threads, command, environment).
    runs = []
    notes = []
    if a.no_numpy:
        notes.append("NumPy: skipped (--no-numpy)")
    elif not importable(a.python, "numpy"):
        notes.append(f"NumPy: skipped ({a.python} cannot import numpy: pip install numpy)")
    else:
        runs.append(("numpy", 1, [a.python, ROOT / "bench/index_numpy.py", a.design, poses,
                                  str(a.numpy_repeat)], ONE_THREAD_ENV))
    if not a.peer.is_file():
        notes.append(f"numba: skipped (no peer at {a.peer}; --peer PATH)")
    elif not importable(a.python, "numba"):
        notes.append(f"numba: skipped ({a.python} cannot import numba: pip install numba)")
    else:
        for kernel in ("fast", "plain"):
            base = [a.python, a.peer, a.design, poses, str(a.repeat), "--kernel", kernel]
            runs.append((f"numba {kernel}", 1, base, {"NUMBA_NUM_THREADS": "1"}))
            runs.append((f"numba {kernel}", 2, base + ["--parallel"], {"NUMBA_NUM_THREADS": "2"}))
    for label, path in binaries:
        for threads in (1, 2):
            runs.append((f"uru3 {label}" if len(binaries) > 1 else "uru3", threads,
                         [path, "bench", "--design", a.design, "--poses", poses,
                          "--repeat", str(a.repeat), "--threads", str(threads)], {}))
    for n in notes:
        print(n)

    records, failed = [], []
    for r in range(a.rounds):
        # Interleaved; each round starts one configuration later.
        k = r % len(runs)
        for name, threads, cmd, env in runs[k:] + runs[:k]:
            label = f"round {r + 1}: {name}, {threads} thread(s)"
            idle = wait_idle(a.idle_busy, a.idle_wait, label)
            try:
                obj, wall, foreign = run_json([str(c) for c in cmd], env)
            except RuntimeError as e:
                print(f"error: {label}: {e}", file=sys.stderr)
                failed.append(label)
                continue
            records.append({"round": r + 1, "name": name, "threads": threads,
                            "command": [str(c) for c in cmd], "env": env, "idle": idle,
                            "wall_s": round(wall, 3), "foreign_cores": round(foreign, 3),
                            "poses_per_second": rate(name, obj), "result": obj})
            print(f"  {label}: {rate(name, obj) / 1e6:.2f} M poses/s "
                  f"(others used {foreign:.2f} cores)", file=sys.stderr)

    # Medians over the rounds.
    med = {}
    for rec in records:
        med.setdefault((rec["name"], rec["threads"]), []).append(rec["poses_per_second"])
    med = {k: statistics.median(v) for k, v in med.items()}
    names = list(dict.fromkeys(name for name, _, _, _ in runs))
    ref = "numba fast" if ("numba fast", 1) in med else "numpy"
    print()
    print(f"CPU: {cpu['model']}, {cores} cores; flags: {' '.join(cpu['flags'])}")
    if peak:
        print(f"peak (one core, {peak['unit']}): {peak['mul_add_gflops']} GFLOP/s with separate "
              f"multiplies and adds, {peak['fma_gflops']} with FMA")
    simd = sorted({rec["result"]["simd"] for rec in records
                   if rec["name"].startswith("uru3") and "simd" in rec["result"]})
    n = records[0]["result"]["poses"] if records else "no"
    print(f"{n} poses ({poses.name}), {a.design.name}, "
          f"{a.rounds} interleaved rounds, medians; each run the best of its evaluations "
          f"(uru3 --repeat {a.repeat}, simd {'/'.join(simd) or '–'}; numba {a.repeat}; "
          f"NumPy {a.numpy_repeat})")
    print()
    print(f"| implementation | 1 thread (M poses/s) | 2 threads | 2 threads / 1 | "
          f"÷ {ref}, 1 thread | ÷ {ref}, 2 threads |")
    print("| --- | --- | --- | --- | --- | --- |")
    r1, r2 = med.get((ref, 1)), med.get((ref, 2))
    for name in names:
        one, two = med.get((name, 1)), med.get((name, 2))
        print(f"| {name} | {fmt_rate(one)} | {fmt_rate(two)} | {fmt_ratio(two, one)} | "
              f"{fmt_ratio(one, r1)} | {fmt_ratio(two, r2)} |")
    busy = [rec for rec in records if not rec["idle"]["idle"]]
    worst = max((rec["foreign_cores"] for rec in records), default=0.0)
    print()
    print(f"idle check: {len(records) - len(busy)} of {len(records)} runs started on idle cores "
          f"(< {100 * a.idle_busy:.0f}% busy); others used at most {worst:.2f} cores during a run; "
          f"load average now {os.getloadavg()[0]:.2f}")

    # Checksums: every run against the first.
    ok = not failed
    if records:
        c0 = records[0]["result"]["checksum"]
        worst_rel = max(abs(rec["result"]["checksum"] - c0) / abs(c0) if c0 else 0.0
                        for rec in records)
        oks = {rec["result"]["ok"] for rec in records}
        agree = worst_rel <= CHECKSUM_RTOL and len(oks) == 1
        ok &= agree
        print(f"checksums {'agree' if agree else 'DISAGREE'}: largest relative difference "
              f"{worst_rel:.1e} (limit {CHECKSUM_RTOL:g}); ok rows {sorted(oks)}")
    if failed:
        print(f"failed runs: {', '.join(failed)}")

    out = a.json_out or target / "bench/compare.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "cpu": cpu, "peak": peak, "python": platform.python_version(),
        "settings": {"design": str(a.design), "poses": str(poses), "rounds": a.rounds,
                     "repeat": a.repeat, "numpy_repeat": a.numpy_repeat,
                     "idle_busy": a.idle_busy, "idle_wait": a.idle_wait},
        "notes": notes, "failed": failed,
        "medians": [{"name": k[0], "threads": k[1], "poses_per_second": v}
                    for k, v in med.items()],
        "runs": records}, indent=1))
    print(f"raw results: {out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
