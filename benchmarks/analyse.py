"""Time of one full analysis (median of several) and of the brute-force cross-check, on one core.

    python benchmarks/analyse.py [CONFIG] [--repeat N]

Prints both times and their ratio from this one run. Target (the one-engine issue): <= 20 ms per analysis
(every metric, both CS profiles).
"""
from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from hdopt.engine.analysis import analyse
from hdopt.config import load_config

REPO = Path(__file__).resolve().parents[1]


def _brute_module():
    spec = importlib.util.spec_from_file_location("brute", REPO / "tests" / "support" / "brute.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["brute"] = mod
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(REPO / "configs" / "seed_base.yaml"))
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cfg = load_config(args.config)
    design, numerics = cfg.design(), cfg.numerics()
    analyse(design, numerics)                          # warm-up (imports, caches)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        a = analyse(design, numerics)
        times.append(time.perf_counter() - t0)
    fast = statistics.median(times)

    brute = _brute_module()
    t0 = time.perf_counter()
    bm = brute.BruteMesh(design, a.tooth)
    us, bphi, bx, by = bm.primary(np.linspace(0.0, a.tooth.l3, 241), refine=80)
    p = a.backlash["conjugate"].pairs
    g = bm.gap_right(np.r_[p.phi, -p.phi], bx, by)
    phi = np.linspace(-np.pi / 2, np.pi / 2, 6001)
    curve = bm.gap_right(phi, bx, by, n_flank=801, cs_phi=bphi)
    margin, _ = brute.margin_beyond_walls(phi, curve, (bphi.min(), bphi.max()), numerics.contact_tolerance)
    slow = time.perf_counter() - t0
    del us, g

    print(f"design: {args.config}")
    print(f"full analysis (median of {args.repeat}, one core): {fast * 1e3:8.2f} ms   "
          f"[min {min(times) * 1e3:.2f}, max {max(times) * 1e3:.2f}]   target <= 20 ms: "
          f"{'met' if fast <= 0.020 else 'NOT met'}")
    print(f"brute-force cross-check (241 flank points, 20001 poses, pairs + 6001-pose margin): {slow:8.2f} s")
    print(f"speed-up of the fast solver over the brute force: {slow / fast:8.0f} x")
    b = a.backlash["conjugate"]
    print(f"conjugate CS: margin fast {b.margin.value * 1e3:.4f} um, brute {margin * 1e3:.4f} um; least gap fast "
          f"{b.least_gap.value * 1e3:.4f} um, brute {np.nanmin(curve) * 1e3:.4f} um")


if __name__ == "__main__":
    main()
