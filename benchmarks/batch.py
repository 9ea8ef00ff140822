"""Cost of hdopt.batch.evaluate_batch against the per-design Objectives.evaluate, on one core, one run.

    python benchmarks/batch.py [--sizes 100 1000] [--serial 100] [--config configs/seed_base.yaml]

Random designs across the optimisation bounds (rho 0.45-0.85 mm, gamma 7-16 deg). For each batch size:
ms per design (wall and CPU) of evaluate_batch with the batched Gauss-Newton circles and with the exact
(MINPACK) circles, and the per-design path on the first --serial designs of the batch (its cost does not
depend on the batch size), their ratio, the largest relative difference of F and the fallbacks. Target
(issue 3): <= 2 ms per design for a batch of 1000.
"""
from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import hdopt  # noqa: E402
from hdopt import batch  # noqa: E402
from hdopt.objectives import Objectives  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def timed(fn, n):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, (time.perf_counter() - w) / n * 1e3, (time.process_time() - c) / n * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--serial", type=int, default=100, help="designs timed on the per-design path")
    ap.add_argument("--config", default=str(REPO / "configs" / "seed_base.yaml"))
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    obj = Objectives(hdopt.load_config(args.config))
    rng = np.random.default_rng(0)
    n_max = max(args.sizes)
    X_all = np.c_[rng.uniform(0.45, 0.85, n_max), rng.uniform(0.45, 0.85, n_max), rng.uniform(7, 16, n_max)]
    batch.evaluate_batch(obj, X_all[:3])                      # warm-up
    obj.evaluate(X_all[:3])
    obj._cache.clear()
    ns = min(args.serial, n_max)
    ev, t_ser, c_ser = timed(lambda: obj.evaluate(X_all[:ns]), ns)
    obj._cache.clear()
    print(f"per-design Objectives.evaluate ({ns} designs): {t_ser:.2f} ms/design wall, {c_ser:.2f} CPU")
    for n in args.sizes:
        X = X_all[:n]
        for exact in (False, True):
            (F, G, valid, rule), t, c = timed(lambda: batch.evaluate_batch(obj, X, exact_fit=exact), n)
            fb = dict(batch.last_stats["fallback"])
            with np.errstate(invalid="ignore", divide="ignore"):
                rel = np.abs(F[:ns] - ev.F[:n]) / np.abs(ev.F[:n])
            worst = np.nanmax(rel, axis=0) if np.isfinite(rel).any() else np.full(F.shape[1], np.nan)
            print(f"batch {n:5d} {'exact fit' if exact else 'GN fit   '}: {t:.2f} ms/design wall, {c:.2f} CPU "
                  f"(x{t_ser / t:.1f} vs per-design); fallbacks {len(fb)} {sorted(set(fb.values()))}; "
                  f"max rel diff of F on the first {min(n, ns)} ({', '.join(obj.names)}): "
                  f"{', '.join(f'{v:.1e}' for v in worst)}")


if __name__ == "__main__":
    main()
