"""Cost of `hdopt tolerance` and of a robust objective, on one core.

    python benchmarks/tolerance.py [--samples 2000] [--evals 400]

Prints, from this run: the wall time of `run_tolerance` on configs/seed_tolerance.yaml with that many
samples (the Monte Carlo through the batched engine and the first-order sensitivities; the target of the
tolerance issue: <= 10 s at 2000 samples), and of the same optimisation with and without one robust
objective (interference_margin_um@p5 in place of interference_margin_um; target <= 3 x).
"""
from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import hdopt  # noqa: E402
from hdopt.optimise.run import run_optimise  # noqa: E402
from hdopt.workflows.tolerance import run_tolerance  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--evals", type=int, default=400, help="evaluations of each optimisation (pop 40)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cfg = hdopt.load_config(REPO / "configs" / "seed_tolerance.yaml", [f"tolerance.samples={args.samples}"])
    run_tolerance(hdopt.load_config(cfg, ["tolerance.samples=20"]))          # warm-up: imports, CasADi graphs
    t0 = time.perf_counter()
    r = run_tolerance(cfg)
    t_tol = time.perf_counter() - t0
    print(f"hdopt tolerance, {args.samples} samples: {t_tol:.2f} s ({t_tol / args.samples * 1e3:.2f} ms a sample; "
          f"target <= 10 s at 2000); interference probability {r.summary['interference_probability']:.1%}")
    pop = 40
    gens = max(1, args.evals // pop)
    base = [f"optimise.pop_size={pop}", f"optimise.generations={gens}", "optimise.select.weights=null"]
    times = {}
    for label, objectives, constraints in (
            ("plain", "[backlash_mean_um, backlash_std_um, interference_margin_um, conjugate_length_mm]",
             "{interference_margin_um: 0.0}"),
            ("robust", "[backlash_mean_um, backlash_std_um, interference_margin_um@p5, conjugate_length_mm]",
             "{interference_margin_um: 0.0}")):
        c = hdopt.load_config(REPO / "configs" / "seed_tolerance.yaml",
                              [*base, f"optimise.objectives={objectives}", f"optimise.constraints={constraints}"])
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_optimise(c, Path(tmp) / "run")
            times[label] = time.perf_counter() - t0
        print(f"optimise, {pop * gens} evaluations, {label}: {times[label]:.2f} s")
    print(f"robust / plain: {times['robust'] / times['plain']:.2f} x (target <= 3 x)")


if __name__ == "__main__":
    main()
