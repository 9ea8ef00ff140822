"""Cost of hdopt.Objectives on a batch of designs, on one core: evaluate, jacobian, and analyse.

    python benchmarks/objectives.py [--n 1000] [--config configs/seed_base.yaml]

Prints ms per design (wall and CPU) for obj.evaluate and obj.jacobian (both design-batched) over one batch
of random designs across the optimisation bounds (rho 0.45-0.85 mm, gamma 7-16 deg), their ratio, the
plain `analyse` path (both CS profiles)
per design and the speed-up of evaluate over it, all from this run; and evaluate of every metric of
summary.json (both CS profiles, the engine's full mode). Targets (the one-engine issue): evaluate <= 1.5 ms
a design at batch 1000, every metric <= 4 ms, jacobian <= 2.5 x evaluate. And evaluate of the default
objectives and constraints (MODEL.md §8: working backlash, cv, margin, teeth in contact; margin and root
index bounded) against the four objectives they replaced (backlash mean, std, margin, conjugate length;
margin bounded), in alternating rounds (target of the objectives issue: <= 1.15 x a design).
"""
from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import hdopt  # noqa: E402
from hdopt.engine.analysis import analyse
from hdopt.problem.objectives import Objectives

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--config", default=str(REPO / "configs" / "seed_base.yaml"))
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    obj = Objectives(hdopt.load_config(args.config))
    rng = np.random.default_rng(0)
    X = np.c_[rng.uniform(0.45, 0.85, args.n), rng.uniform(0.45, 0.85, args.n), rng.uniform(7, 16, args.n)]
    obj.evaluate(X[:2])
    obj.jacobian(X[:2])                                    # warm-up: imports, CasADi graphs

    def timed(fn):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        return out, (time.perf_counter() - w) / args.n, (time.process_time() - c) / args.n

    every = Objectives(hdopt.load_config(args.config, ["optimise.objectives=[fitted_cs_max_dev_um, double_contact_length_mm, "
                                                       "conjugate_backlash_mean_um, fitted_backlash_mean_um]",
                                                       "optimise.select.weights=null"]))
    every.evaluate(X[:2])
    ev, t_eval, c_eval = timed(lambda: obj.evaluate(X))
    _, t_every, c_every = timed(lambda: every.evaluate(X))     # full mode, both profiles: every metric
    _, t_jac, c_jac = timed(lambda: obj.jacobian(X))

    def analyse_all():
        for x in X:
            try:
                analyse(obj.design(x), obj.numerics)
            except hdopt.InvalidDesign:
                pass

    _, t_an, c_an = timed(analyse_all)

    before = Objectives(hdopt.load_config(args.config, [
        "optimise.objectives=[backlash_mean_um, backlash_std_um, interference_margin_um, conjugate_length_mm]",
        "optimise.constraints={interference_margin_um: 0}", "optimise.select.weights=null"]))
    before.evaluate(X[:2])
    rounds = []
    for _ in range(3):                                    # alternating: both see the machine's drift
        t_new = timed(lambda: obj.evaluate(X))[1]
        t_old = timed(lambda: before.evaluate(X))[1]
        rounds.append((t_new, t_old))
    ratio = statistics.median(a / b for a, b in rounds)

    print(f"batch of {args.n} designs ({int(ev.valid.sum())} valid), one core; ms per design, wall (CPU)")
    print(f"evaluate            : {t_eval * 1e3:8.2f} ({c_eval * 1e3:.2f})   target <= 1.5 ms: "
          f"{'met' if t_eval <= 1.5e-3 else 'NOT met'}")
    print(f"every metric (full) : {t_every * 1e3:8.2f} ({c_every * 1e3:.2f})   target <= 4 ms: "
          f"{'met' if t_every <= 4e-3 else 'NOT met'}")
    print(f"jacobian            : {t_jac * 1e3:8.2f} ({c_jac * 1e3:.2f})   ratio to evaluate {t_jac / t_eval:5.2f} "
          f"(target <= 2.5: {'met' if t_jac <= 2.5 * t_eval else 'NOT met'})")
    print(f"analyse (both CS)   : {t_an * 1e3:8.2f} ({c_an * 1e3:.2f})   speed-up of evaluate over analyse "
          f"{t_an / t_eval:5.2f} x")
    print(f"default objectives  : {statistics.median(a for a, _ in rounds) * 1e3:8.2f} against the old four "
          f"{statistics.median(b for _, b in rounds) * 1e3:.2f}: ratio {ratio:5.3f} (median of 3 rounds; target "
          f"<= 1.15: {'met' if ratio <= 1.15 else 'NOT met'})")


if __name__ == "__main__":
    main()
