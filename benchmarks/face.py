"""The face width's cost (issue 28: a 5-section analyse at most 3x a planar one): a 5-section `analyse_face` of
configs/seed_face.yaml against a planar `analyse` of the same design, best of --repeat, on one core.

    python benchmarks/face.py [--repeat 5] [--config configs/seed_face.yaml]

Prints the times (ms) and their ratios: the face alone (`analyse_face` with the design section's planar
analysis at hand, as `hdopt analyse` runs it: every section in one batch against its fitted CS), the face
from scratch (it analyses the design section for its fitted CS too), and `hdopt analyse`'s whole work with a
face (the planar analysis and the face). A script, not a test: this machine's speed drifts, quote ratios.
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


if __name__ == "__main__":
    main()
