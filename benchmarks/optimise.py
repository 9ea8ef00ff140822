"""Wall time of `hdopt optimise` runs, serial and on Dask workers, the most any split of a generation over
the workers can give with this model, and the hypervolume with and without gradient refinement, all
from this run.

    python benchmarks/optimise.py [--evals 10000] [--pop 100 400] [--workers 2] [--rounds 2]
                                  [--refine-points 4] [--no-bound] [--config configs/seed_pareto.yaml]
                                  [--set KEY=VALUE ...]

For each population P of --pop: the config's optimisation with pop_size = P and generations = evals / P,
serial and with `parallel.backend: dask` on a local cluster of --workers processes, --rounds times in
turn (serial, dask, serial, dask, ...: this machine's speed drifts by 10-20 % from minute to minute, and
runs side by side see the same drift). Prints the wall times of the generations (run.json `wall_time_s`;
the refinement, the cluster's start and the final files are timed apart), ms a design, the speed-up of
each round and that of the median times, and whether every run found the same evaluations (they must).

The bound (unless --no-bound): every third generation of the first serial run evaluated by the model
alone, whole in one process, and in --workers processes each evaluating its share at the same moment (no
client, no Dask, no transfer), timed by the slower share; the ratio of the sums is the most any split of
those generations over the workers can give. It is below --workers where a generation is small: a
vectorised batch costs less a design the more designs it holds (its root finders and the least gap's
refinement take a round of calls however few designs are left), and a share is a smaller batch.

The first serial run of the first population also refines --refine-points front points: its run.json
holds the hypervolume before and after refinement.
Targets (issue 4): 10,000 evaluations serial <= 30 s; 2 workers >= 1.7 x serial. `--evals 400` is a
quick check.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import hdopt
from hdopt.optimise.run import run_optimise

REPO = Path(__file__).resolve().parents[1]
TARGET_SERIAL_S, TARGET_SPEEDUP = 30.0, 1.7


def run(config, overrides, out) -> tuple[dict, float]:
    t = time.perf_counter()
    r = run_optimise(hdopt.load_config(config, overrides), out)
    return r, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=10_000, help="evaluations of each run (pop x generations)")
    ap.add_argument("--pop", type=int, nargs="+", default=[100, 400], help="populations, each a set of runs")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2, help="serial and dask runs, in turn")
    ap.add_argument("--refine-points", type=int, default=4, help="front points refined in the first serial run")
    ap.add_argument("--no-bound", dest="bound", action="store_false", help="skip the model-alone split bound")
    ap.add_argument("--config", default=str(REPO / "configs" / "seed_pareto.yaml"))
    ap.add_argument("--set", dest="sets", action="append", default=[], help="extra config override (repeatable)")
    args = ap.parse_args()
    summary = []
    for i, pop in enumerate(args.pop):
        summary.append(bench_population(args, pop, args.refine_points if i == 0 else 0))
    print("\nsummary (median times of the rounds):")
    for pop, n, ms, md, bound in summary:
        scaled = ms * 10_000 / n
        print(f"  pop {pop:5d}: serial {ms:5.1f} s for {n} evaluations (10,000: {scaled:.1f} s, target <= "
              f"{TARGET_SERIAL_S:.0f} s: {'met' if scaled <= TARGET_SERIAL_S else 'NOT met'}); {args.workers} Dask "
              f"workers {md:5.1f} s, {ms / md:.2f} x (target >= {TARGET_SPEEDUP}: "
              f"{'met' if ms / md >= TARGET_SPEEDUP else 'NOT met'})"
              + ("" if bound is None else f"; any split of a generation: at most {bound[0] / bound[1]:.2f} x"))


def bench_population(args, pop: int, refine_points: int):
    gens = max(1, round(args.evals / pop))
    base = [f"optimise.pop_size={pop}", f"optimise.generations={gens}", *args.sets]
    print(f"config {args.config}: pop {pop} x {gens} generations = {pop * gens} evaluations, {args.rounds} round(s)")
    serial_s, dask_s, same, first = [], [], [], None
    with tempfile.TemporaryDirectory(prefix="hdopt-bench-") as tmp:
        for k in range(args.rounds):
            refine = refine_points if k == 0 else 0
            serial, t_serial_all = run(args.config, [*base, "optimise.parallel.backend=serial",
                                                     f"optimise.refine.points={refine}"], Path(tmp) / f"serial{k}")
            dask, t_dask_all = run(args.config, [*base, "optimise.parallel.backend=dask",
                                                 f"optimise.parallel.workers={args.workers}",
                                                 "optimise.refine.points=0"], Path(tmp) / f"dask{k}")
            first = first or serial
            serial_s.append(serial["wall_time_s"])
            dask_s.append(dask["wall_time_s"])
            same.append(_same_evaluations(Path(tmp) / "serial0", Path(tmp) / f"serial{k}")
                        and _same_evaluations(Path(tmp) / "serial0", Path(tmp) / f"dask{k}"))
            n = serial["evaluations"]
            print(f"round {k + 1}: serial {serial['wall_time_s']:6.1f} s ({1e3 * serial['wall_time_s'] / n:5.2f} ms a "
                  f"design; with {'refinement and ' if refine else ''}files {t_serial_all:.1f} s)   "
                  f"dask x{args.workers} {dask['wall_time_s']:6.1f} s ({1e3 * dask['wall_time_s'] / n:5.2f} ms a "
                  f"design; with cluster start and files {t_dask_all:.1f} s)   "
                  f"speed-up {serial['wall_time_s'] / dask['wall_time_s']:.2f} x")
        bound = split_bound(first["config"], Path(tmp) / "serial0", args.workers) if args.bound else None
    n = first["evaluations"]
    ms, md = statistics.median(serial_s), statistics.median(dask_s)
    print(f"speed-up of the median times {ms / md:.2f} x on {args.workers} workers")
    print(f"same evaluations in every run, serial and dask (so the same front before refinement): {all(same)}")
    if bound:
        whole, split = bound
        print(f"the model alone, a generation in one process {whole:.1f} ms, in {args.workers} processes at once "
              f"{split:.1f} ms (the slower share): at most {whole / split:.2f} x from any split of a generation")
    print(f"hypervolume of the optimiser front: {first['hypervolume']['final']:.5f}")
    r = first.get("refine")
    if r and "hv_before" in r:
        print(f"refinement of {r['points']} points: hdopt.refine HV {r['hv_before']:.5f} -> {r['hv_after']:.5f} "
              f"(x {r['hv_after'] / r['hv_before']:.4f}); run's map {r['hv_before_run_map']:.5f} -> "
              f"{r['hv_after_run_map']:.5f}; {r['added']} points added, {r['kept_on_front']} kept on the front")
        print("  kkt per point: " + ", ".join(f"{p['kkt']:.2e}" if p["kkt"] is not None else "—"
                                              for p in r["per_point"]))
    elif r:
        print(f"refinement: {r.get('note')}")
    return pop, n, ms, md, bound


def _share_worker(inbox, outbox, start, config) -> None:
    from hdopt.optimise.evaluator import evaluate_batch
    while (job := inbox.get()) is not None:
        X, together = job
        if together:
            start.wait()
        t = time.perf_counter()
        evaluate_batch(config, X, 0)
        outbox.put(time.perf_counter() - t)


def split_bound(config: dict, run: Path, workers: int, every: int = 3) -> tuple[float, float]:
    """ms a generation of the run in run/: evaluated whole in one process, and in `workers` processes
    each evaluating its share (`evaluator.partition`) at once, the slower of them (means over every
    `every`-th generation)."""
    import multiprocessing as mp

    import numpy as np
    import pyarrow.parquet as pq

    from hdopt.optimise.evaluator import partition

    df = pq.read_table(run / "evaluations.parquet", columns=["generation", "rho_a", "rho_f", "gamma_deg"]).to_pandas()
    gens = [g[["rho_a", "rho_f", "gamma_deg"]].to_numpy() for _, g in df.groupby("generation")][::every]
    gens = [X for X in gens if len(X) >= workers]             # a share for every process
    ctx = mp.get_context("spawn")
    start, outbox = ctx.Barrier(workers), ctx.Queue()
    inboxes = [ctx.Queue() for _ in range(workers)]
    procs = [ctx.Process(target=_share_worker, args=(q, outbox, start, config), daemon=True) for q in inboxes]
    for p in procs:
        p.start()
    whole, split = [], []
    try:
        for q in inboxes:                            # each process's model built and its code warm, untimed
            q.put((gens[0], False))
        for _ in inboxes:
            outbox.get()
        for X in gens:
            inboxes[0].put((X, False))
            whole.append(outbox.get())
            shares = partition(len(X), None, workers)
            for q, s in zip(inboxes, shares):
                q.put((X[s], True))
            split.append(max(outbox.get() for _ in shares))
    finally:
        for q in inboxes:
            q.put(None)
        for p in procs:
            p.join()
    return 1e3 * float(np.mean(whole)), 1e3 * float(np.mean(split))


def _same_evaluations(a: Path, b: Path) -> bool:
    import pandas as pd
    import pyarrow.parquet as pq

    try:
        pd.testing.assert_frame_equal(pq.read_table(a / "evaluations.parquet").to_pandas(),
                                      pq.read_table(b / "evaluations.parquet").to_pandas(), check_exact=True)
    except AssertionError:
        return False
    return True


if __name__ == "__main__":
    main()
