"""The face width's cost (issue 28: a 5-section analyse at most 3x a planar one, the batched evaluate with 5
sections at most 5.5x a planar one a design): a 5-section `analyse_face` of configs/seed_face.yaml against a
planar `analyse` of the same design, and `Objectives.evaluate` of the default objectives at the face's worst
sections (`x@face`) against the planar defaults on --n random designs, best of --repeat, on one core.

    python benchmarks/face.py [--repeat 5] [--n 300] [--config configs/seed_face.yaml]

Prints the times (ms) and their ratios: the face alone (`analyse_face` with the design section's planar
analysis at hand, as `hdopt analyse` runs it: every section in one batch against its fitted CS), the face
from scratch (it analyses the design section for its fitted CS too), and `hdopt analyse`'s whole work with a
face (the planar analysis and the face); the evaluate of both, alternating (--rounds), in ms a design. A script,
not a test: this machine's speed drifts, quote ratios.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def best(fn, repeat: int) -> float:
    """The least wall time of repeat calls of fn, seconds."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--config", default=str(REPO / "configs" / "seed_face.yaml"))
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    from hdopt.config import load_config
    from hdopt.engine.analysis import analyse
    from hdopt.workflows.face import analyse_face

    cfg = load_config(args.config)
    d, numerics = cfg.design(), cfg.numerics()
    nominal = analyse(d, numerics)                       # warm-up, and the planar analysis the face reuses
    analyse_face(cfg, nominal)
    planar = best(lambda: analyse(d, numerics), args.repeat)
    face = best(lambda: analyse_face(cfg, nominal), args.repeat)
    scratch = best(lambda: analyse_face(cfg), args.repeat)
    whole = best(lambda: analyse_face(cfg, analyse(d, numerics)), args.repeat)
    n = cfg.face.sections
    print(f"{args.config}: {n} sections, best of {args.repeat}, one core")
    print(f"  planar analyse                      {planar * 1e3:8.1f} ms")
    print(f"  analyse_face (planar at hand)       {face * 1e3:8.1f} ms   {face / planar:5.2f}x planar "
          f"(target <= 3x; {face / planar / n:.2f}x a section)")
    print(f"  analyse_face from scratch           {scratch * 1e3:8.1f} ms   {scratch / planar:5.2f}x planar")
    print(f"  hdopt analyse's work with the face  {whole * 1e3:8.1f} ms   {whole / planar:5.2f}x planar")
    evaluate_ratio(cfg, args)


def evaluate_ratio(cfg, args) -> None:
    """`Objectives.evaluate` of the default objectives and constraints (MODEL.md §8) planar, and at the face's
    worst sections (every one `x@face` but the root index), on the same random designs, the two alternating."""
    import numpy as np

    from hdopt.config import load_config
    from hdopt.metrics import DEFAULT_CONSTRAINTS, DEFAULT_OBJECTIVES
    from hdopt.problem.objectives import Objectives

    face = [f"{n}@face" for n in DEFAULT_OBJECTIVES]
    cons = ", ".join(f"{n}@face: {v}" if n != "root_stress_index" else f"{n}: {v}" for n, v in DEFAULT_CONSTRAINTS.items())
    planar = Objectives(load_config(cfg.as_dict(), ["face=null"]))
    faced = Objectives(load_config(cfg.as_dict(), [f"optimise.objectives=[{', '.join(face)}]",
                                                  f"optimise.constraints={{{cons}}}"]))
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(0.45, 0.85, args.n), rng.uniform(0.45, 0.85, args.n), rng.uniform(7, 16, args.n)])
    planar.evaluate(X[:4]), faced.evaluate(X[:4])
    rows = []
    for _ in range(args.rounds):
        rows.append((best(lambda: planar.evaluate(X), 2) / args.n, best(lambda: faced.evaluate(X), 2) / args.n))
    p, f = (float(np.median([r[i] for r in rows])) for i in (0, 1))
    n = cfg.face.sections
    print(f"  evaluate planar (defaults)          {p * 1e3:8.3f} ms a design ({args.n} designs, median of "
          f"{args.rounds} rounds)")
    print(f"  evaluate at the face's worst        {f * 1e3:8.3f} ms a design   {f / p:5.2f}x planar "
          f"(target <= 5.5x; {f / p / n:.2f}x a section)")


if __name__ == "__main__":
    main()
