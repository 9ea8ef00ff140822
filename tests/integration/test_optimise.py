"""`hdopt optimise` (OUTPUTS.md): the files and their consistency, the front, same seed same run, resume after
SIGKILL (once between generations, and at random moments), failures inside workers, the Dask and process
backends against the serial run, and NSGA-II against random search. Small budgets and coarse numerics."""
from __future__ import annotations

import json
import math
import os
import pickle
import random
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import hdopt
from conftest import REPO

CONFIG = REPO / "configs" / "seed_pareto.yaml"
FAST = ["analysis.pose_samples=361", "analysis.flank_samples=121", "analysis.gap_flank_samples=81",
        "analysis.gap_pose_samples=91"]
SMALL = ["optimise.pop_size=8", "optimise.generations=4", "optimise.parallel.batch_size=4", *FAST]
LONG = ["optimise.pop_size=8", "optimise.generations=10", *FAST]
FAULTS = "raise:5,13"                       # two designs of the first two generations raise
KILL = "kill:19"                            # the worker evaluating design 19 dies (once)
KILL_3 = "kill:16,17,18"                    # three deaths of one batch's workers: sent again three times
KILL_4 = "kill:16,17,18,19"                 # four: more than optimise.parallel.retries (3), the batch fails
FILES = ("evaluations.parquet", "evaluations.csv", "pareto.csv", "representatives.csv", "run.json", "selected.json",
         "pareto_scatter.png", "pareto_parallel.png", "checkpoint.pkl")


def sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def cli(*args, env=None, timeout=600):
    e = {**os.environ, **(env or {})}
    return subprocess.run([sys.executable, "-m", "hdopt.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=e)


def optimise(out, overrides=SMALL, *extra, env=None, figures=False):
    # the report has its own tests (test_report.py): these runs skip it, and the figures but where asked for
    r = cli("optimise", CONFIG, "--out", out, *sets(overrides), "--no-report", *([] if figures else ["--no-figures"]),
            *extra, env=env)
    assert r.returncode == 0, r.stderr + r.stdout
    return out


def popen(out, overrides, *extra):
    return subprocess.Popen([sys.executable, "-m", "hdopt.cli", "optimise", str(CONFIG), "--out", str(out),
                             *sets(overrides), "--no-report", *extra], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def evaluations(out) -> pd.DataFrame:
    return pq.read_table(Path(out) / "evaluations.parquet").to_pandas()


def run_json(out) -> dict:
    return json.loads((Path(out) / "run.json").read_text())


def assert_same_run(a, b):
    """Same evaluations (every column, exactly), same pareto.csv (byte for byte), same hypervolumes."""
    ta, tb = pq.read_table(Path(a) / "evaluations.parquet"), pq.read_table(Path(b) / "evaluations.parquet")
    assert ta.schema == tb.schema
    pd.testing.assert_frame_equal(ta.to_pandas(), tb.to_pandas(), check_exact=True)   # NaN equals NaN here
    assert (Path(a) / "pareto.csv").read_bytes() == (Path(b) / "pareto.csv").read_bytes()
    ha = [h["hv"] for h in run_json(a)["hypervolume"]["per_generation"]]
    hb = [h["hv"] for h in run_json(b)["hypervolume"]["per_generation"]]
    assert ha == hb
    assert run_json(a)["front_diagnostics"] == run_json(b)["front_diagnostics"]


def senses():
    cfg = hdopt.load_config(CONFIG)
    return hdopt.Objectives(cfg).names, hdopt.Objectives(cfg).senses


def dominates(a, b) -> bool:
    return bool(np.all(a <= b) and np.any(a < b))


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    return optimise(tmp_path_factory.mktemp("serial") / "run", figures=True)


@pytest.fixture(scope="module")
def faulty_serial(tmp_path_factory):
    return optimise(tmp_path_factory.mktemp("faulty") / "run", SMALL, env={"HDOPT_FAULT_INJECT": FAULTS})


# ---------------------------------------------------------------------------------------- files
def test_files_present_and_consistent(serial_run):
    out = serial_run
    for name in FILES:
        assert (out / name).is_file(), name
    ev = evaluations(out)
    run = run_json(out)
    names, _ = senses()
    n = 8 * 4
    assert len(ev) == run["evaluations"] == n
    assert list(ev["eval_id"]) == list(range(n))
    assert sorted(ev["generation"].unique()) == [1, 2, 3, 4] and (ev.groupby("generation").size() == 8).all()
    for col in ("generation", "rho_a", "rho_f", "gamma_deg", "valid", "status", "rule", "error", *names,
                "g_interference_margin_um", "cv", "feasible"):
        assert col in ev.columns, col
    assert set(ev["status"]) <= {"ok", "invalid", "failed"}
    assert (ev["valid"] == (ev["status"] == "ok")).all()
    ok = ev[ev.valid]
    np.testing.assert_allclose(ok["g_interference_margin_um"], 0.0 - ok["interference_margin_um"], atol=1e-12)
    assert run["infeasible"] is None
    assert (ev["feasible"] == (ev["valid"] & (ev["cv"] <= 0))).all()
    for lo_hi, v in zip(([0.45, 0.85], [0.45, 0.85], [7, 16]), ("rho_a", "rho_f", "gamma_deg")):
        assert ev[v].between(*lo_hi).all()
    csv = pd.read_csv(out / "evaluations.csv")
    assert list(csv.columns) == list(ev.columns)
    np.testing.assert_allclose(csv[names].to_numpy(float), ev[names].to_numpy(float), rtol=1e-11)
    assert run["counts"]["ok"] + run["counts"]["invalid"] + run["counts"]["failed"] == n
    assert run["counts"]["feasible"] == int(ev["feasible"].sum()) > 0
    # provenance
    for key in ("versions", "config", "config_hash", "seed", "algorithm", "evaluations", "wall_time_s",
                "hypervolume"):
        assert key in run, key
    assert run["versions"]["pymoo"] and run["versions"]["hdopt"] == hdopt.__version__
    assert run["config"]["optimise"]["pop_size"] == 8 and run["seed"] == 1 and run["algorithm"] == "nsga2"
    hv = [h["hv"] for h in run["hypervolume"]["per_generation"]]
    fixed = run["hypervolume"]["map"]["fixed_at_generation"]
    assert len(hv) == 4 and all(v is None for v in hv[:fixed - 1]) and None not in hv[fixed - 1:]
    assert all(b >= a for a, b in zip(hv[fixed - 1:], hv[fixed:])) and hv[-1] > 0   # a fixed map, a growing archive
    assert run["hypervolume"]["final"] == hv[-1]
    assert len(run["hypervolume"]["map"]["reference"]) == len(names)
    # the map's offset and scale are the best and the range of the first feasible designs
    first = ev[ev.feasible & (ev.generation <= fixed)]
    s = np.where(np.array(senses()[1]) == "max", -1.0, 1.0)
    Fm = first[names].to_numpy(float) * s
    np.testing.assert_allclose(run["hypervolume"]["map"]["offset_min_form"], Fm.min(axis=0), rtol=1e-12)
    np.testing.assert_allclose(run["hypervolume"]["map"]["scale"], Fm.max(axis=0) - Fm.min(axis=0), rtol=1e-12)
    # the front's rows are evaluations, value for value
    front = pd.read_csv(out / "pareto.csv")
    assert len(front) == run["front_size"] > 0
    merged = front.merge(ev, on="eval_id", suffixes=("", "_ev"))
    assert len(merged) == len(front)
    for c in ("rho_a", "rho_f", "gamma_deg", *names):
        np.testing.assert_allclose(merged[c], merged[c + "_ev"], rtol=1e-11)


OLD_FOUR = "optimise.objectives=[backlash_mean_um, backlash_std_um, interference_margin_um, conjugate_length_mm]"


def test_run_json_carries_the_front_diagnostics_of_pareto_csv(serial_run):
    """MODEL.md §8: run.json's front_diagnostics are those of pareto.csv's designs and the run's box."""
    from hdopt.optimise.diagnostics import from_run

    run = run_json(serial_run)
    d = run["front_diagnostics"]
    front = pd.read_csv(serial_run / "pareto.csv")
    assert d["designs"] == len(front) == run["front_size"] >= 3
    assert set(d) >= {"spearman", "effective_dimension", "eigen_shares", "at_bounds", "warnings"}
    assert list(d["spearman"]) == run["objectives"] and list(d["at_bounds"]) == list(run["variables"])
    again = from_run(run, front)                                 # from the file (12 digits): the same ranks
    assert again["warnings"] == d["warnings"] and again["at_bounds"] == d["at_bounds"]
    assert again["effective_dimension"] == d["effective_dimension"]
    for a, row in d["spearman"].items():
        for b, rho in row.items():
            assert rho == pytest.approx(again["spearman"][a][b], abs=1e-9)
            assert rho == pytest.approx(front[a].rank().corr(front[b].rank()), abs=1e-9)
    assert sum(d["eigen_shares"]) == pytest.approx(1.0)


def test_the_old_four_objectives_rank_the_front_alike_and_the_cli_says_so(tmp_path):
    """The four objectives of before MODEL.md §8's change rank the front alike (Spearman 0.99+ on the full
    default run): even a run of 48 designs shows it, in run.json and in the command's output."""
    out = tmp_path / "old"
    r = cli("optimise", CONFIG, "--out", out, *sets([OLD_FOUR, "optimise.pop_size=12", "optimise.generations=4",
                                                     *FAST]), "--no-report", "--no-figures")
    assert r.returncode == 0, r.stderr + r.stdout
    d = run_json(out)["front_diagnostics"]
    assert d["effective_dimension"] == 1
    alike = [w for w in d["warnings"] if "rank the front" in w]
    assert len(alike) >= 5                                          # of the 6 pairs
    assert "backlash_mean_um and backlash_std_um rank the front alike (ρ = " in alike[0]
    assert alike[0].endswith("one of them adds nothing")
    said = " ".join(r.stdout.split())                               # rich wraps lines
    assert "front diagnostics (effective dimension 1 of 4 objectives" in said
    for w in d["warnings"]:
        assert " ".join(w.split()) in said, w


def test_selected_designs_carry_their_analysis(serial_run):
    sel = json.loads((serial_run / "selected.json").read_text())
    front = pd.read_csv(serial_run / "pareto.csv")
    names, _ = senses()
    assert sel["asf"] is not None and sel["weights"] == [0.4, 0.2, 0.2, 0.2]
    cfg = hdopt.load_config(CONFIG, FAST)
    for key in ("knee", "asf"):
        e = sel[key]
        if e is None:
            assert key == "knee" and sel["knee_note"]
            continue
        row = front.iloc[e["pareto_row"]]
        assert e["eval_id"] == row["eval_id"]
        d = e["design"]
        a = hdopt.analyse(replace(cfg.design(), rho_a=d["rho_a"], rho_f=d["rho_f"], gamma=math.radians(d["gamma_deg"])),
                          cfg.numerics())
        m = a.metrics()
        assert e["analysis"]["metrics"]["fitted"]["backlash_mean_um"] == pytest.approx(
            m["fitted"]["backlash_mean_um"], rel=1e-12)
        assert e["analysis"]["metrics"]["conjugate_length_mm"] == pytest.approx(m["conjugate_length_mm"], rel=1e-12)
        for n in names:
            assert e["objectives"][n] == pytest.approx(row[n], rel=1e-10)
    if sel["knee"] is not None:
        assert sel["knee"]["pareto_row"] in sel["high_tradeoff_rows"]


def test_front_is_feasible_non_dominated_and_complete(serial_run):
    names, sn = senses()
    s = np.where(np.array(sn) == "max", -1.0, 1.0)
    ev = evaluations(serial_run)
    front = pd.read_csv(serial_run / "pareto.csv")
    assert front["feasible"].all() and (front["g_interference_margin_um"] <= 0).all()
    F = front[names].to_numpy(float) * s
    for i in range(len(F)):
        for j in range(len(F)):
            assert not dominates(F[j], F[i]), (i, j)
    # every feasible design evaluated is on the front or dominated by a point of it
    on = set(front["eval_id"])
    for _, row in ev[ev.feasible & ~ev.eval_id.isin(on)].iterrows():
        f = row[names].to_numpy(float) * s
        assert any(dominates(g, f) or np.array_equal(g, f) for g in F), row["eval_id"]


def test_representatives_spread_over_the_front_from_the_knee_and_the_asf_choice(serial_run):
    front = pd.read_csv(serial_run / "pareto.csv")
    reps = pd.read_csv(serial_run / "representatives.csv")
    sel = json.loads((serial_run / "selected.json").read_text())
    assert len(reps) == min(12, len(front)) and reps["pareto_row"].is_unique
    assert list(reps.columns[:2]) == ["pareto_row", "role"] and list(reps.columns[2:]) == list(front.columns)
    assert sel["representative_rows"] == list(reps["pareto_row"])
    for _, r in reps.iterrows():                       # each the front's row it names
        assert r["eval_id"] == front.loc[r["pareto_row"], "eval_id"]
    chosen = [sel[k]["pareto_row"] for k in ("knee", "asf") if sel[k] is not None]
    assert list(reps["pareto_row"][:len(set(chosen))]) == list(dict.fromkeys(chosen))


def test_spread_is_greedy_farthest_point():
    from hdopt.optimise.front import spread

    Z = np.array([[0.0, 0.0], [1.0, 1.0], [0.1, 0.0], [1.0, 0.0], [0.5, 0.5], [0.0, 1.0], [0.0, 1.0]])
    assert spread(Z, 4, [4]) == [4, 0, 1, 3]         # the middle, then the farthest corners in turn
    assert spread(Z, 20, [4]) == [4, 0, 1, 3, 5, 2]  # all distinct points, the repeated one once
    assert spread(Z, 3, []) == [0, 1, 3] and spread(Z, 0, [4]) == [] and spread(Z[:0], 3, []) == []


def test_a_run_without_a_feasible_design_says_why(tmp_path):
    """Exit 0, every file written, and the run names the constraint, the best value reached and its design."""
    out = tmp_path / "run"
    r = cli("optimise", CONFIG, "--out", out, *sets([*SMALL, "optimise.constraints.interference_margin_um=1000"]))
    assert r.returncode == 0, r.stderr
    run = run_json(out)
    inf = run["infeasible"]
    assert inf is not None and "interference_margin_um >= 1000" in inf["message"]
    c = inf["constraints"]["interference_margin_um"]
    ev = evaluations(out)
    best = ev.loc[ev["interference_margin_um"].idxmax()]
    assert c["best"] == pytest.approx(best["interference_margin_um"], rel=1e-12) and c["eval_id"] == best["eval_id"]
    assert c["design"] == pytest.approx({v: best[v] for v in ("rho_a", "rho_f", "gamma_deg")}, rel=1e-12)
    assert "no design met the constraints: interference_margin_um >= 1000" in " ".join(r.stdout.split())
    assert len(pd.read_csv(out / "pareto.csv")) == 0 and len(pd.read_csv(out / "representatives.csv")) == 0
    for name in FILES:
        assert (out / name).is_file(), name


def test_plot_redraws_an_optimise_folder(serial_run):
    before = {n: (serial_run / n).stat().st_mtime_ns for n in ("pareto_scatter.png", "pareto_parallel.png")}
    time.sleep(0.02)
    r = cli("plot", serial_run)
    assert r.returncode == 0, r.stderr
    assert "pareto_scatter.png" in r.stdout and "pareto_parallel.png" in r.stdout
    for n, t in before.items():
        assert (serial_run / n).stat().st_mtime_ns > t
        assert (serial_run / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_figures_leaves_them_to_plot(serial_run, tmp_path):
    """--no-figures: the same run without its PNGs (run.json's files say so); `hdopt plot` draws them later,
    the same images as the run's own."""
    out = optimise(tmp_path / "bare")
    assert not list(out.glob("*.png"))
    assert not any(f.endswith(".png") for f in run_json(out)["files"])
    assert {"pareto_scatter.png", "pareto_parallel.png"} <= set(run_json(serial_run)["files"])
    assert_same_run(serial_run, out)
    r = cli("plot", out)
    assert r.returncode == 0, r.stderr
    for name in ("pareto_scatter.png", "pareto_parallel.png"):
        assert (out / name).read_bytes() == (serial_run / name).read_bytes(), name


# ---------------------------------------------------------------------------------- reproducibility
def test_same_seed_same_run_and_another_seed_differs(serial_run, tmp_path):
    from hdopt.optimise.run import run_optimise

    run_optimise(hdopt.load_config(CONFIG, SMALL), tmp_path / "again", figures=False)            # in-process, same seed
    assert_same_run(serial_run, tmp_path / "again")
    run_optimise(hdopt.load_config(CONFIG, [*SMALL, "optimise.seed=2"]), tmp_path / "seed2", figures=False)
    assert not np.array_equal(evaluations(serial_run)["rho_a"], evaluations(tmp_path / "seed2")["rho_a"])


def test_resume_after_sigkill_between_generations_equals_uninterrupted(serial_run, tmp_path):
    out = tmp_path / "killed"
    p = popen(out, SMALL)
    deadline = time.time() + 300
    while len(list((out / "chunks").glob("gen_*.parquet"))) < 2:   # generation 2 is being checkpointed
        assert p.poll() is None, "the run ended before it could be killed"
        assert time.time() < deadline
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert p.returncode == -signal.SIGKILL
    assert not (out / "run.json").exists()
    state = pickle.loads((out / "checkpoint.pkl").read_bytes())
    assert 1 <= state["generation"] < 4
    optimise(out, SMALL, "--resume")
    assert_same_run(serial_run, out)
    assert run_json(out)["sessions"] == 2


def _assert_intact(out: Path) -> None:
    """Every file of the run folder (temporaries aside) reads completely."""
    for p in out.rglob("*"):
        if p.is_dir() or (p.name.startswith(".") and p.name.endswith(".tmp")):
            continue
        if p.suffix == ".parquet":
            pq.read_table(p)
        elif p.suffix == ".csv":
            pd.read_csv(p)
        elif p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".pkl":
            pickle.loads(p.read_bytes())
        elif p.suffix == ".png":
            b = p.read_bytes()
            assert b[:8] == b"\x89PNG\r\n\x1a\n" and b[-8:-4] == b"IEND", p


def _generation(out: Path):
    p = out / "checkpoint.pkl"
    return pickle.loads(p.read_bytes())["generation"] if p.exists() else None


@pytest.mark.slow
def test_killed_at_random_moments_then_resumed_equals_uninterrupted(tmp_path):
    from hdopt.optimise.run import run_optimise

    ref = tmp_path / "reference"
    run_optimise(hdopt.load_config(CONFIG, LONG), ref, figures=False)
    out = tmp_path / "killed"
    # first, one kill certainly mid-run: once generation 3 is checkpointed
    p = popen(out, LONG, "--resume")              # --resume without a checkpoint starts the run
    while (_generation(out) or 0) < 3:
        assert p.poll() is None, "the run ended before it could be killed"
        time.sleep(0.005)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert 3 <= _generation(out) < 10 and not (out / "run.json").exists()
    _assert_intact(out)
    # then at random moments: start-up, generations, the final files, or a finished run being rewritten
    rng = random.Random(6)
    kills, moments = 0, []
    for attempt in range(40):
        if kills == 5:
            break
        p = popen(out, LONG, "--resume")
        try:
            p.wait(timeout=rng.uniform(0.3, 5.0))
            assert p.returncode == 0
            moments.append("finished")
            continue
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGKILL)
            p.wait()
        kills += 1
        moments.append(_generation(out))
        _assert_intact(out)
    assert kills == 5, moments
    optimise(out, LONG, "--resume")
    _assert_intact(out)
    assert not list(out.rglob(".*.tmp")), "temporaries left after the last resume"
    assert_same_run(ref, out)


def test_existing_run_needs_resume_and_the_same_config(serial_run, tmp_path):
    r = cli("optimise", CONFIG, "--out", serial_run, *sets(SMALL))
    assert r.returncode == 2 and "--resume" in r.stderr and "Traceback" not in r.stderr
    r = cli("optimise", CONFIG, "--out", serial_run, *sets([*SMALL, "optimise.seed=5"]), "--resume")
    assert r.returncode == 2 and "optimise.seed" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# ------------------------------------------------------------------------------- failures, backends
def test_failed_designs_are_recorded_and_the_run_goes_on(faulty_serial):
    ev = evaluations(faulty_serial)
    failed = ev[ev.status == "failed"]
    assert list(failed["eval_id"]) == [5, 13]
    assert failed["error"].str.contains("RuntimeError: injected fault").all()
    assert not failed["valid"].any() and not failed["feasible"].any() and failed["interference_margin_um"].isna().all()
    assert len(ev) == 32 and run_json(faulty_serial)["counts"]["failed"] == 2
    assert not pd.read_csv(faulty_serial / "pareto.csv")["eval_id"].isin([5, 13]).any()


def test_process_pool_survives_a_killed_worker_and_equals_serial(faulty_serial, tmp_path):
    out = tmp_path / "processes"
    optimise(out, [*SMALL, "optimise.parallel.backend=processes", "optimise.parallel.workers=2"],
             env={"HDOPT_FAULT_INJECT": f"{FAULTS};{KILL}", "HDOPT_FAULT_STATE": str(tmp_path)})
    assert (tmp_path / "kill-19").exists(), "the worker was not killed"
    run = run_json(out)
    assert run["resubmitted_batches"] >= 1 and run["evaluator"]["backend"] == "processes"
    assert_same_run(faulty_serial, out)


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
@pytest.mark.parametrize("backend", ["processes", "dask"])
def test_workers_do_not_outlive_a_killed_run(backend, tmp_path):
    out = tmp_path / "run"
    p = popen(out, [*SMALL, "optimise.generations=50", f"optimise.parallel.backend={backend}"])
    deadline = time.time() + 300
    while (_generation(out) or 0) < 1:                # workers are up and evaluating
        assert p.poll() is None and time.time() < deadline
        time.sleep(0.01)
    workers = _children(p.pid)
    assert len(workers) >= 2, workers
    p.send_signal(signal.SIGKILL)
    p.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.1)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()]
    for w in alive:                                   # do not leave them running on a shared machine
        os.kill(w, signal.SIGKILL)
    assert not alive, f"{len(alive)} worker(s) outlived the killed run"


def test_dask_two_workers_equal_serial(serial_run, tmp_path):
    out = optimise(tmp_path / "dask", [*SMALL, "optimise.parallel.backend=dask", "optimise.parallel.workers=2"])
    ev = run_json(out)["evaluator"]
    assert ev["backend"] == "dask" and ev["workers"] == 2
    assert_same_run(serial_run, out)


def test_dask_scheduler_address_equals_serial(serial_run, tmp_path):
    """A cluster started elsewhere (here: another process), reached through optimise.parallel.scheduler_address."""
    code = ("import sys, logging\nfrom distributed import LocalCluster\n"
            "c = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR)\n"
            "print(c.scheduler_address, flush=True)\nsys.stdin.read()\nc.close()\n")
    with subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                          stderr=subprocess.DEVNULL, text=True) as cluster:
        try:
            address = cluster.stdout.readline().strip()
            assert address.startswith("tcp://"), address
            out = optimise(tmp_path / "remote", [*SMALL, "optimise.parallel.backend=dask",
                                                 f"optimise.parallel.scheduler_address={address}"])
        finally:
            cluster.stdin.close()                # the cluster closes when its stdin does
            cluster.wait(timeout=60)
    ev = run_json(out)["evaluator"]
    assert ev["scheduler_address"] == address and ev["workers"] == 2
    assert_same_run(serial_run, out)


def test_dask_run_survives_killed_workers_and_equals_serial(faulty_serial, tmp_path):
    """The batch 16-19 kills its worker three times: each time the local cluster's nanny starts another,
    and the evaluator sends the batch again, to the actors there are then."""
    out = tmp_path / "dask"
    optimise(out, [*SMALL, "optimise.parallel.backend=dask", "optimise.parallel.workers=2"],
             env={"HDOPT_FAULT_INJECT": f"{FAULTS};{KILL_3}", "HDOPT_FAULT_STATE": str(tmp_path)})
    assert all((tmp_path / f"kill-{i}").exists() for i in (16, 17, 18)), "the workers were not killed"
    run = run_json(out)
    assert run["resubmitted_batches"] == 3 and run["evaluator"]["dispatch"] == "actors"
    assert_same_run(faulty_serial, out)


def test_dask_batch_lost_more_often_than_retries_fails_its_designs_only(faulty_serial, tmp_path):
    out = tmp_path / "dask"
    optimise(out, [*SMALL, "optimise.parallel.backend=dask", "optimise.parallel.workers=2"],
             env={"HDOPT_FAULT_INJECT": f"{FAULTS};{KILL_4}", "HDOPT_FAULT_STATE": str(tmp_path)})
    ev, ref = evaluations(out), evaluations(faulty_serial)
    lost = ev[ev.eval_id.isin([16, 17, 18, 19])]
    assert (lost.status == "failed").all() and lost.error.str.contains("worker lost 4 times").all()
    assert run_json(out)["counts"]["failed"] == 2 + 4 and len(ev) == len(ref)
    same = ev.eval_id < 16                   # from then on the optimiser goes its own way
    cols = ["eval_id", "status", *senses()[0]]
    pd.testing.assert_frame_equal(ev.loc[same, cols].reset_index(drop=True),
                                  ref.loc[same, cols].reset_index(drop=True), check_exact=True)


# ----------------------------------------------------------------------------------------- quality
def test_nsga2_front_beats_random_search_with_the_same_budget(tmp_path):
    """On two of the default objectives (the working backlash against the margin, the default constraints),
    168 evaluations of NSGA-II give a front of larger hypervolume than three random samples of the box. (With
    all four default objectives in this three-variable box, random sampling is as good at such budgets: 0.28
    against 0.29-0.33 at 168 evaluations, 0.44 against 0.42-0.43 at 1,000 - a front that trades fills its box.)"""
    from hdopt.optimise.front import hypervolume, nondominated
    from hdopt.optimise.run import signs

    overrides = ["optimise.objectives=[backlash_working_mean_um, interference_margin_um]",
                 "optimise.select.weights=null", "optimise.pop_size=12", "optimise.generations=14", *FAST]
    from hdopt.optimise.run import run_optimise

    run = run_optimise(hdopt.load_config(CONFIG, overrides), tmp_path / "nsga2", figures=False)
    cfg = hdopt.load_config(CONFIG, overrides)
    obj = hdopt.Objectives(cfg)
    s = signs(obj.senses)
    m = run["hypervolume"]["map"]
    hv_map = {"offset": np.array(m["offset_min_form"]), "scale": np.array(m["scale"]),
              "reference_normalised": np.array(m["reference_normalised"])}
    lo, hi = np.array([[0.45, 0.85], [0.45, 0.85], [7.0, 16.0]]).T
    random_hv = []
    for seed in (11, 12, 13):
        X = lo + (hi - lo) * np.random.default_rng(seed).random((run["evaluations"], 3))
        e = obj.evaluate(X)
        F = e.F[e.valid & np.all(e.G <= 0, axis=1)]
        random_hv.append(hypervolume(F[nondominated(F * s)], s, hv_map))
    assert run["hypervolume"]["final"] > max(random_hv), (run["hypervolume"]["final"], random_hv)


class Interrupt(Exception):
    pass


@pytest.mark.parametrize("algorithm", ["nsga2", "nsga3", "agemoea"])
def test_each_algorithm_resumes_to_the_same_run(algorithm, tmp_path):
    from hdopt.optimise.run import run_optimise

    cfg = hdopt.load_config(CONFIG, ["optimise.pop_size=8", "optimise.generations=3",
                                     f"optimise.algorithm={algorithm}", *FAST])
    run = run_optimise(cfg, tmp_path / "whole", figures=False)
    assert run["algorithm"] == algorithm and run["evaluations"] >= 16 and run["front_size"] >= 1

    def stop_after_first(report):
        if report["generation"] == 1:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_optimise(cfg, tmp_path / "cut", progress=stop_after_first, figures=False)
    assert not (tmp_path / "cut" / "run.json").exists()
    run_optimise(cfg, tmp_path / "cut", resume=True, figures=False)
    assert_same_run(tmp_path / "whole", tmp_path / "cut")


def test_refinement_goes_into_run_json_and_the_front(tmp_path):
    from hdopt.optimise.run import run_optimise

    names, sn = senses()
    run = run_optimise(hdopt.load_config(CONFIG, [*SMALL, "optimise.refine.points=2", "optimise.refine.max_iter=3"]),
                       tmp_path, figures=False)
    r = run["refine"]
    assert r["points"] == 2 and len(r["per_point"]) == 2
    assert all("kkt" in p for p in r["per_point"])
    assert r["hv_after"] >= r["hv_before"] and r["hv_after_run_map"] >= r["hv_before_run_map"]
    front = pd.read_csv(tmp_path / "pareto.csv")
    assert set(front["source"]) <= {"optimiser", "refine"}
    assert (front["source"] == "refine").sum() == r["kept_on_front"]
    s = np.where(np.array(sn) == "max", -1.0, 1.0)
    F = front[names].to_numpy(float) * s
    assert not any(dominates(F[j], F[i]) for i in range(len(F)) for j in range(len(F)))


def test_pareto_figures_are_images_of_the_expected_size(serial_run):
    from matplotlib.image import imread

    for name, (min_h, min_w) in {"pareto_scatter.png": (900, 900), "pareto_parallel.png": (400, 900)}.items():
        img = imread(serial_run / name)
        assert img.shape[0] >= min_h and img.shape[1] >= min_w, (name, img.shape)
        assert img[..., :3].std() > 0.05, name                 # something is drawn, not a blank page
