"""Time of one full analysis (median of several) and of the brute-force cross-check, on one core.

    python benchmarks/analyse.py [CONFIG] [--repeat N]

Prints both times and their ratio from this one run. Target (the one-engine issue): <= 20 ms per analysis
(every metric, both CS profiles). Then where the time of one analysis, and of a batch of one design's
default objectives (a batch's fixed cost), goes: in the root finders' rounds (`roots.lockstep`: one
vectorised call of the model a round, each waiting for the one before) and in the rest (the stages that
run once a batch).
"""
from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import functools  # noqa: E402
import math  # noqa: E402
import importlib.util  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from hdopt.config import load_config  # noqa: E402
from hdopt.engine import backlash  # noqa: E402
from hdopt.engine.analysis import analyse  # noqa: E402
from hdopt.numerics import roots  # noqa: E402
from hdopt.problem.objectives import Objectives  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _brute_module():
    spec = importlib.util.spec_from_file_location("brute", REPO / "tests" / "support" / "brute.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["brute"] = mod
    spec.loader.exec_module(mod)
    return mod


def rounds_split(run, repeat: int) -> tuple[float, float, int]:
    """(total s, s spent in the root finders' rounds, rounds) of the quickest of `repeat` calls of run:
    every `roots.lockstep` timed while it runs (the engine's modules read it by name)."""
    original = roots.lockstep
    spent = [0.0, 0]

    def timed(fun, *steps):
        def counted(x, idx):
            spent[1] += 1
            return fun(x, idx)
        t0 = time.perf_counter()
        try:
            return original(counted, *steps)
        finally:
            spent[0] += time.perf_counter() - t0

    best = (math.inf, 0.0, 0)
    roots.lockstep = backlash.lockstep = timed
    try:
        for _ in range(repeat):
            spent[:] = [0.0, 0]
            t0 = time.perf_counter()
            run()
            total = time.perf_counter() - t0
            best = min(best, (total, spent[0], spent[1]))
    finally:
        roots.lockstep = backlash.lockstep = original
    return best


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
    objectives = Objectives(cfg)
    one = np.array([[functools.reduce(getattr, key.split("."), cfg) for key, _ in cfg.variables().values()]])
    objectives.evaluate(one)
    for label, run in (("full analysis", lambda: analyse(design, numerics)),
                       ("batch of one, default objectives", lambda: objectives.evaluate(one))):
        total, in_rounds, n = rounds_split(run, args.repeat)
        print(f"{label}: {total * 1e3:6.2f} ms = {in_rounds * 1e3:6.2f} ms in {n} root-finder rounds "
              f"({in_rounds / max(n, 1) * 1e3:.2f} ms a round) + {(total - in_rounds) * 1e3:6.2f} ms once a batch")
    print(f"conjugate CS: margin fast {b.margin.value * 1e3:.4f} um, brute {margin * 1e3:.4f} um; least gap fast "
          f"{b.least_gap.value * 1e3:.4f} um, brute {np.nanmin(curve) * 1e3:.4f} um")


if __name__ == "__main__":
    main()
