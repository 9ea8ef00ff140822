"""The engine's speed against another commit, side by side: rounds of the same measurements, the two
versions in turn, each in a fresh process on one core, and the ratios of their medians.

    python benchmarks/compare.py REV [--rounds 3] [--n 1000] [--config configs/seed_base.yaml]

REV (a commit, tag or branch) is checked out into a temporary git worktree and imported from there (its
`hdopt` on PYTHONPATH, this environment's packages); this tree is the other version. Each round measures,
in each version: `Objectives.evaluate` of the default objectives on a batch of --n random designs (best of
3), of every metric of summary.json (full mode, best of 2), `analyse` of the config's design and a batch
of one (best of 15 each). This machine's speed drifts by tens of percent from minute to minute: the
versions alternate within each round, so both see the same drift, and only ratios from one run are quoted.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

MEASURE = r"""
import json, os, sys, time
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
import numpy as np
import hdopt
from hdopt.engine.analysis import analyse
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
config, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(0)
X = np.c_[rng.uniform(0.45, 0.85, n), rng.uniform(0.45, 0.85, n), rng.uniform(7, 16, n)]
obj = hdopt.Objectives(hdopt.load_config(config))
every = hdopt.Objectives(hdopt.load_config(config, [
    "optimise.objectives=[fitted_cs_max_dev_um, double_contact_length_mm, conjugate_backlash_mean_um, "
    "fitted_backlash_mean_um]", "optimise.select.weights=null"]))
cfg = hdopt.load_config(config)
design, numerics = cfg.design(), cfg.numerics()
obj.evaluate(X[:2]); every.evaluate(X[:2]); analyse(design, numerics)


def best(fn, k):
    out = []
    for _ in range(k):
        t = time.perf_counter(); fn(); out.append(time.perf_counter() - t)
    return min(out)


assert hdopt.__file__.startswith(os.getcwd()), (hdopt.__file__, os.getcwd())   # this tree's hdopt
print(json.dumps({"evaluate_ms_a_design": best(lambda: obj.evaluate(X), 3) / n * 1e3,
                  "every_metric_ms_a_design": best(lambda: every.evaluate(X), 2) / n * 1e3,
                  "analyse_ms": best(lambda: analyse(design, numerics), 15) * 1e3,
                  "batch_of_one_ms": best(lambda: obj.evaluate(X[:1]), 15) * 1e3}))
"""


def measure(tree: Path, config: str, n: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    r = subprocess.run([sys.executable, "-c", MEASURE, config, str(n)], cwd=tree, env=env, capture_output=True,
                       text=True, check=False)
    if r.returncode != 0:
        raise SystemExit(f"measuring {tree} failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the commit to compare with (checked out into a temporary worktree)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--n", type=int, default=1000, help="designs of the batch")
    ap.add_argument("--config", default=str(REPO / "configs" / "seed_base.yaml"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="hdopt-compare-") as tmp:
        other = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "--quiet", str(other), args.rev],
                       check=True)
        try:
            runs = {"this": [], args.rev: []}
            for k in range(args.rounds):
                for name, tree in ((args.rev, other), ("this", REPO)):
                    m = measure(tree, args.config, args.n)
                    runs[name].append(m)
                    print(f"round {k + 1} {name:>12s}: " + "  ".join(f"{key} {v:.3f}" for key, v in m.items()),
                          flush=True)
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(other)], check=False)
    print(f"\nmedians over {args.rounds} rounds, {args.rev} -> this tree (speed-up):")
    for key in runs["this"][0]:
        a = statistics.median(r[key] for r in runs[args.rev])
        b = statistics.median(r[key] for r in runs["this"])
        print(f"  {key:26s} {a:9.3f} -> {b:9.3f}   {a / b:5.2f} x")


if __name__ == "__main__":
    main()
