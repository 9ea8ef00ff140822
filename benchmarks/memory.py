"""Peak memory of a long `hdopt optimise` run: is it bounded by a generation, not by the evaluations?

    python benchmarks/memory.py [--evals 100000] [--pop 100] [--synthetic] [--config configs/seed_pareto.yaml]

Runs the optimisation (serial, in this process) and samples the resident memory after every generation
(/proc/self/statm); prints the peak (VmHWM), the memory after the first tenth of the run and at
its end (the growth over the rest is what the evaluations would add if they were kept in memory), the front
size (the archive is the one thing that grows with the run) and the sizes of the files.

With the real model a design costs tens of ms (see benchmarks/objectives.py), so 100,000 evaluations take
an hour or more. `--synthetic` swaps the model, in this benchmark only, for a cheap analytic stand-in with
the same objectives and constraint names (smooth functions of the three variables with a DTLZ-like
distance from a front, a constraint feasible in a band, an invalid corner): it measures the run machinery itself — chunks,
checkpoints, archive, the streamed assembly of evaluations.parquet — at 100,000 evaluations in a minute or
two. The model's own memory per batch is the same at any run length.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import hdopt
import hdopt.optimise.evaluator as evaluator
from hdopt.problem.objectives import Evaluation
from hdopt.optimise.run import run_optimise

REPO = Path(__file__).resolve().parents[1]
PAGE = os.sysconf("SC_PAGE_SIZE")


def peak_mb() -> float:
    """Peak resident memory of this process image (VmHWM). Not getrusage's ru_maxrss: Linux carries that
    over from the parent across fork and exec, so a benchmark started by a big process reads its size."""
    with open("/proc/self/status") as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith("VmHWM:")) / 1024


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 2**20


class Synthetic:
    """Four conflicting objectives of the unit-scaled variables, one constraint (the configured margin bound)."""

    def __init__(self, real):
        self.names, self.senses, self.variables = list(real.names), list(real.senses), list(real.variables)
        self.constraint_names = list(real.constraint_names)
        self.bounds = real.cfg.optimise.variables
        self.bound = [real.cfg.optimise.constraints[n] for n in self.constraint_names]

    def evaluate(self, X):
        X = np.atleast_2d(X)
        lo = np.array([self.bounds["rho_a"][0], self.bounds["rho_f"][0], self.bounds["gamma_deg"][0]])
        hi = np.array([self.bounds["rho_a"][1], self.bounds["rho_f"][1], self.bounds["gamma_deg"][1]])
        u = (X - lo) / (hi - lo)
        g = 4 * (u[:, 2] - 0.3) ** 2 + (u[:, 1] - 0.5) ** 2          # distance from the front (as DTLZ's g)
        values = {"backlash_mean_um": (50 + 40 * u[:, 0]) * (1 + g),
                  "backlash_std_um": (50 + 40 * (1 - u[:, 0]) ** 2) * (1 + g),
                  "interference_margin_um": 0.05 - 20 * (u[:, 1] - 0.5) ** 2 - 0.01 * u[:, 0],
                  "conjugate_length_mm": 0.42 - 0.02 * g - 0.01 * u[:, 0] ** 2}
        F = np.column_stack([values.get(n, u.sum(axis=1)) for n in self.names])
        G = np.column_stack([b - values.get(n, u.sum(axis=1)) if "margin" in n or "length" in n
                             else values.get(n, u.sum(axis=1)) - b for n, b in zip(self.constraint_names, self.bound)])
        valid = u[:, 0] + u[:, 1] < 1.9
        F[~valid], G[~valid] = np.nan, np.nan
        return Evaluation(F, G, valid, [None if v else "synthetic_invalid" for v in valid])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=100_000)
    ap.add_argument("--pop", type=int, default=100)
    ap.add_argument("--synthetic", action="store_true", help="a cheap stand-in for the model (this benchmark only)")
    ap.add_argument("--config", default=str(REPO / "configs" / "seed_pareto.yaml"))
    args = ap.parse_args()
    gens = max(1, round(args.evals / args.pop))
    cfg = hdopt.load_config(args.config, [f"optimise.pop_size={args.pop}", f"optimise.generations={gens}",
                                          "optimise.parallel.backend=serial"])
    if args.synthetic:
        real = hdopt.Objectives(cfg)
        stand_in = Synthetic(real)
        evaluator.objectives_for = lambda config: stand_in      # the serial backend's per-process model
    samples = []

    def progress(r: dict) -> None:
        samples.append((r["generation"], r["evaluations"], rss_mb(), r["front_size"]))

    print(f"{'synthetic' if args.synthetic else 'real'} model: pop {args.pop} x {gens} generations = "
          f"{args.pop * gens} evaluations; memory before the run {rss_mb():.0f} MB")
    with tempfile.TemporaryDirectory(prefix="hdopt-mem-") as tmp:
        t = time.perf_counter()
        run = run_optimise(cfg, tmp, progress=progress)
        wall = time.perf_counter() - t
        sizes = {p.name: p.stat().st_size for p in Path(tmp).iterdir() if p.is_file()}
        n_chunks = len(list((Path(tmp) / "chunks").iterdir()))
    peak = peak_mb()
    first = next(s for s in samples if s[0] >= max(1, gens // 10))
    last = samples[-1]
    print(f"{run['evaluations']} evaluations in {wall:.1f} s ({run['ms_per_evaluation']:.3f} ms a design), "
          f"{n_chunks} chunks, front {last[3]} designs")
    print(f"resident memory: after generation {first[0]} ({first[1]} evaluations) {first[2]:.0f} MB, "
          f"at the end ({last[1]}) {last[2]:.0f} MB: growth {last[2] - first[2]:+.0f} MB over "
          f"{last[1] - first[1]} evaluations; peak (VmHWM, finishing included) {peak:.0f} MB")
    print("files: " + ", ".join(f"{k} {v / 2**20:.1f} MB" for k, v in sorted(sizes.items())))
    half = next(s for s in samples if s[0] >= max(1, gens // 2))
    print("json: " + json.dumps({"evaluations": last[1], "peak_mb": peak, "rss_mb_at_tenth": first[2],
                                 "rss_mb_at_half": half[2], "rss_mb_at_end": last[2], "front": last[3]}))


if __name__ == "__main__":
    main()
