"""Pareto optimisation of the flexspline tooth (rho_a, rho_f, gamma_deg) on pymoo (the only module that
imports pymoo).

    summary = run_optimise(cfg, out, resume=False, progress=None)

- `DesignProblem`: a vectorised pymoo Problem over hdopt.Objectives (through an evaluator of
  hdopt.evaluator, serial, processes or Dask). Objectives are minimised in pymoo ('max' ones negated); the
  constraints are Objectives' G (<= 0 feasible) plus one more, 0 for a valid design and 1e9 for an invalid
  or failed one, so such a design is infeasible (ranked last by constraint violation), never a crash.
- Generations run as pymoo's ask-and-tell loop. After each one the evaluations go to a chunk file and the
  whole state (the pickled algorithm with its numpy Generator, numpy's and Python's global RNG states, the
  archive, the hypervolume history) to checkpoint.pkl, both atomically; `resume=True` continues from the
  checkpoint and ends exactly as an uninterrupted run with the same seed.
- The front (pareto.csv) is the feasible non-dominated set of every design evaluated (the archive), not
  only of the last population. Its hypervolume is computed after each generation by pymoo's HV on the
  objectives in minimisation form, mapped affinely so that the feasible designs of the first generation
  span [0, 1] in each objective (the front's later points may go below 0, so HV may exceed 1); the
  reference point is 1.1 in each (10 % beyond the worst of them) or `optimise.hv_reference` (objective
  units). The map is fixed once, at the end of the first generation by which two or more different
  feasible designs exist (HV is null before), and stored in the checkpoint and run.json. (A map
  from all valid designs would let the infeasible ones, tens of um into interference, set the margin's
  scale, and the front's real trade-off in the margin would not count.)
- At the end: the knee (pymoo's HighTradeoffPoints on the front normalised to [0, 1]; among several, the
  one nearest the front's ideal) and the ASF choice for `optimise.select.weights` (pymoo's ASF with
  1/weight: a larger weight, a more important objective), each with its full `analyse` metrics
  (selected.json); `optimise.select.representatives` designs spread over the front (representatives.csv:
  greedy farthest-point in the normalised objective space, from the knee and the ASF choice); optional gradient refinement (hdopt.refine) of `optimise.refine.points` front points.
- Last, the front diagnostics of pareto.csv's designs (hdopt.optimise.diagnostics, MODEL.md §8: their rank
  correlations, effective dimension, shares at the bounds and warnings) in run.json's `front_diagnostics`.
"""
from __future__ import annotations

import hashlib
import json
import math
import platform
import random
import sys
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
from pymoo.core.problem import Problem

from .. import __version__
from ..errors import ConfigError, HdoptError
from . import run_store as store
from .diagnostics import front_diagnostics
from .evaluator import OK, BatchResult, make_evaluator
from .front import (
    archive_update,
    empty_archive,
    hv_map,
    hypervolume,
    nondominated,
    select,
)
from .refine import RefineSettings, refine_front

CHECKPOINT_VERSION = 1
INVALID_CV = 1e9
DEPENDENCIES = ("numpy", "scipy", "pymoo", "moocore", "casadi", "pandas", "pyarrow", "dask", "distributed",
                "pydantic", "matplotlib")


# --------------------------------------------------------------------------------------- the problem
class DesignProblem(Problem):
    """The design variables within their bounds -> the objectives (minimised) and constraints."""

    def __init__(self, bounds, senses, n_constraints: int, evaluator=None):
        xl, xu = np.asarray(bounds, dtype=float).T
        super().__init__(n_var=len(xl), n_obj=len(senses), n_ieq_constr=n_constraints + 1, xl=xl, xu=xu,
                         exclude_from_serialization=["evaluator", "last"])
        self.signs = signs(senses)
        self.evaluator = evaluator
        self.next_id = 0                 # evaluation id of the next design (set by the run loop)
        self.last: BatchResult | None = None

    def _evaluate(self, X, out, *args, **kwargs):
        r = self.evaluator.evaluate(X, self.next_id)
        self.last = r
        out["F"], out["G"] = pymoo_values(r, self.signs)


def signs(senses) -> np.ndarray:
    """+1 for 'min', -1 for 'max': F * signs is to be minimised."""
    return np.where(np.asarray(senses) == "max", -1.0, 1.0)


def pymoo_values(r: BatchResult, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ok = np.array([st == OK for st in r.status], dtype=bool)
    F = np.where(ok[:, None], r.F * s, np.inf)
    G = np.where(ok[:, None], r.G, 0.0)
    return F, np.c_[G, np.where(ok, 0.0, INVALID_CV)]


def make_algorithm(o, k: int):
    """The pymoo algorithm of cfg.optimise (nsga2 | nsga3 | agemoea)."""
    n_off = o.n_offsprings or o.pop_size
    if o.algorithm == "nsga2":
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(pop_size=o.pop_size, n_offsprings=n_off)
    if o.algorithm == "agemoea":
        from pymoo.algorithms.moo.age import AGEMOEA

        return AGEMOEA(pop_size=o.pop_size, n_offsprings=n_off)
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.util.ref_dirs import get_reference_directions

    p = 1                                    # the most Das-Dennis directions that fit the population
    while math.comb(p + 1 + k - 1, k - 1) <= o.pop_size:
        p += 1
    return NSGA3(ref_dirs=get_reference_directions("das-dennis", k, n_partitions=p), pop_size=o.pop_size,
                 n_offsprings=n_off)


# ----------------------------------------------------------------------------------- provenance
def config_hash(config: dict) -> str:
    """sha256 of the config without optimise.parallel (the backend never changes a result)."""
    c = json.loads(json.dumps(config))
    c.get("optimise", {}).pop("parallel", None)
    return hashlib.sha256(json.dumps(c, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _first_difference(a: dict, b: dict) -> str:
    fa, fb = _flat(a), _flat(b)
    for key in sorted(set(fa) | set(fb)):
        if not key.startswith("optimise.parallel.") and fa.get(key) != fb.get(key):
            return f"{key}: run {fa.get(key)!r}, now {fb.get(key)!r}"
    return "?"


def versions() -> dict:
    out = {"hdopt": __version__, "python": sys.version.split()[0], "platform": platform.platform()}
    for name in DEPENDENCIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


# ----------------------------------------------------------------------------------- refinement
def check_run_config(cfg) -> None:
    """Rules that need more than the config file (fail before any work)."""
    from ..metrics import DIFFERENTIABLE
    from ..problem.objectives import Objectives

    obj = Objectives(cfg) if cfg.optimise.refine.points > 0 else None
    if obj is not None and obj.robust:
        robust = [n for n in (*cfg.optimise.objectives, *cfg.optimise.constraints) if "@" in n]
        raise ConfigError("optimise.refine.points", cfg.optimise.refine.points,
                          f"gradient refinement needs the gradient of every objective and constraint, and a "
                          f"percentile's ({', '.join(robust)}) would need second derivatives, which hdopt does not "
                          f"have: set refine.points to 0, or refine with plain metrics")
    if obj is not None and not obj.differentiable_variables():
        plain = [s.name for s in obj.specs + obj.constraint_specs if s.metric not in DIFFERENTIABLE]
        raise ConfigError("optimise.refine.points", cfg.optimise.refine.points,
                          f"gradient refinement needs exact derivatives of every objective and constraint; "
                          f"{', '.join(plain)} has none (set 0, or change the objectives)")
    if cfg.flexspline.construction != "standard":
        raise ConfigError("flexspline.construction", cfg.flexspline.construction,
                          "optimising over rho_a, rho_f, gamma_deg needs the standard construction")


def _refine(run: "RunContext", front: dict, m: dict | None) -> dict:
    """`refine.refine_front` on the front; its result as plain arrays and numbers."""
    r = run.cfg.optimise.refine
    s = run.signs
    ref = m["reference"] if m is not None and np.all(m["reference"] * s > (front["F"] * s).min(axis=0)) else None
    settings = RefineSettings(points=r.points, seed=run.cfg.optimise.seed, max_iter=r.max_iter, ref_point=ref)
    res = refine_front(run.obj, front["X"], front["F"], [tuple(b) for b in run.bounds], settings)
    return {"X": np.atleast_2d(res.X), "F": np.atleast_2d(res.F), "G": np.atleast_2d(res.G),
            "kkt": np.asarray(res.kkt, dtype=float), "added": np.asarray(res.added, dtype=bool),
            "status": [str(v) for v in res.status], "hv_before": float(res.hv_before),
            "hv_after": float(res.hv_after), "ref_point": np.asarray(res.ref_point, dtype=float)}


def _analysed(cfg, obj, x) -> dict:
    """The full analyse metrics of one design (as summary.json has them)."""
    from ..engine.analysis import analyse
    from ..io.results import summary
    from ..metrics import flat_metrics

    d = obj.design(x)
    try:
        a = analyse(d, cfg.numerics())
    except HdoptError as exc:
        return {"error": str(exc)}
    sm = summary(a)
    return {"metrics": sm["metrics"], "flat": flat_metrics(a), "derived": sm["derived"],
            "fitted_cs": sm["fitted_cs"], "fitted_cs_error": sm["fitted_cs_error"]}


# ----------------------------------------------------------------------------------- the run
def _report(state: dict, names, s) -> dict:
    h = state["history"][-1] if state["history"] else {}
    F = state["archive"]["F"]
    best = {n: (float((F[:, j] * s[j]).min() * s[j]) if len(F) else None) for j, n in enumerate(names)}
    return {"generation": state["generation"], "generations": state["generations"],
            "evaluations": state["n_evals"], "feasible_share": h.get("feasible_share_total", 0.0),
            "hv": h.get("hv"), "front_size": len(F), "best": best}


def open_run(cfg, out, resume: bool, notes: list | None = None) -> dict | None:
    """The checkpoint of the run in out to continue (None: start afresh), or ConfigError why not; notes
    gets what the user should know (a damaged checkpoint replaced by the previous one)."""
    out = Path(out)
    if not store.has_checkpoint(out):
        return None
    if not resume:
        raise ConfigError("--out", str(out), "holds a run (checkpoint.pkl): add --resume to continue it, "
                          "or choose another folder")
    try:
        state = store.load_checkpoint(out, notes)
    except Exception as exc:  # noqa: BLE001 - any unreadable pickle
        raise HdoptError(f"cannot read {out / store.CHECKPOINT} ({type(exc).__name__}: {exc}); "
                         "start a new run in another folder") from None
    if not isinstance(state, dict) or state.get("version") != CHECKPOINT_VERSION:
        raise HdoptError(f"{out / store.CHECKPOINT} was written by another hdopt version; start a new run")
    config = cfg.as_dict()
    if state["config_hash"] != config_hash(config):
        raise ConfigError("--resume", str(out), "the config differs from the run's ("
                          + _first_difference(state["config"], config) + ")")
    return state


@dataclass(frozen=True)
class RunContext:
    """What a run knows from its config and folder, built once by run_optimise and read by the loop and
    the end of the run (_finalise)."""
    cfg: object                  # the validated config
    obj: object                  # hdopt.Objectives of cfg
    out: Path                    # the run's folder
    names: list                  # objective names
    senses: list                 # 'min' | 'max' per objective
    signs: np.ndarray            # +1 / -1 per objective: F * signs is minimised
    constraint_names: list
    bounds: object               # obj.bounds, (lo, hi) per variable
    metric_senses: dict          # constraint name -> its metric's sense
    hv_ref: np.ndarray | None    # optimise.hv_reference per objective (None: the map's default)
    table_schema: object         # the evaluations' table schema (run_store.schema)
    figures: bool                # draw the Pareto figures at the end

    @classmethod
    def of(cls, cfg, out: Path, figures: bool) -> "RunContext":
        from ..problem.objectives import Objectives

        o = cfg.optimise
        obj = Objectives(cfg)
        names, senses, cnames = list(obj.names), list(obj.senses), list(obj.constraint_names)
        return cls(cfg=cfg, obj=obj, out=out, names=names, senses=senses, signs=signs(senses),
                   constraint_names=cnames, bounds=obj.bounds,
                   metric_senses={s.name: s.sense for s in obj.constraint_specs},
                   hv_ref=None if o.hv_reference is None else np.array([o.hv_reference[n] for n in names],
                                                                        dtype=float),
                   table_schema=store.schema(names, cnames, obj.variables), figures=figures)

    @property
    def variables(self):
        return self.obj.variables


def run_optimise(cfg, out, resume: bool = False, progress: Callable[[dict], None] | None = None,
                 figures: bool = True) -> dict:
    """Run (or continue) the optimisation of cfg.optimise into the folder out; returns run.json's content.
    Without figures, the Pareto figures are not drawn (`hdopt plot` draws them from the folder later)."""
    out = Path(out)
    check_run_config(cfg)
    o = cfg.optimise
    run = RunContext.of(cfg, out, figures)
    k, c = len(run.names), len(run.constraint_names)
    state = open_run(cfg, out, resume)
    t_session = time.perf_counter()
    with make_evaluator(cfg, k, c) as ev, store.Writer(out) as writer:
        if state is None:
            state, algorithm, problem = _start(run, ev)
        else:
            algorithm, problem = _resume(run, state, ev)
        state["sessions"] += 1
        state["evaluator"] = ev.describe()
        resubmitted = state.get("resubmitted", 0)
        if progress:
            progress(_report(state, run.names, run.signs))
        while state["generation"] < o.generations:
            table = _generation(run, state, algorithm, problem)
            state["resubmitted"] = resubmitted + ev.resubmitted
            state["np_random"] = np.random.get_state()
            state["py_random"] = random.getstate()
            writer.generation(state["generation"], table, state)
            if progress:
                progress(_report(state, run.names, run.signs))
    return _finalise(run, state, time.perf_counter() - t_session)


def _start(run: RunContext, ev):
    """A fresh run: the folder cleaned, the seeds set, the algorithm set up, the empty state."""
    o = run.cfg.optimise
    k, c = len(run.names), len(run.constraint_names)
    config = run.cfg.as_dict()
    problem = DesignProblem(run.bounds, run.senses, c, ev)
    store.clean(run.out, 0)
    np.random.seed(o.seed)
    random.seed(o.seed)
    algorithm = make_algorithm(o, k)
    algorithm.setup(problem, seed=o.seed, termination=("n_gen", o.generations), verbose=False)
    state = {"version": CHECKPOINT_VERSION, "config": config, "config_hash": config_hash(config),
             "algorithm": algorithm, "generation": 0, "generations": o.generations, "n_evals": 0, "hv_map": None,
             "archive": empty_archive(k, c, len(run.bounds)), "history": [], "feasible_seen": np.zeros((0, k)),
             "counts": {"ok": 0, "invalid": 0, "failed": 0, "feasible": 0},
             "wall_s": 0.0, "eval_s": 0.0, "sessions": 0}
    return state, algorithm, problem


def _resume(run: RunContext, state: dict, ev):
    """A checkpointed run: the folder cleaned past its generation, its algorithm and RNG states back."""
    store.clean(run.out, state["generation"])
    algorithm = state["algorithm"]
    algorithm.problem.evaluator = ev
    np.random.set_state(state["np_random"])
    random.setstate(state["py_random"])
    return algorithm, algorithm.problem


def _generation(run: RunContext, state: dict, algorithm, problem):
    """One generation: ask, evaluate, tell; the HV map (once), archive, counts and history updated in
    state; returns the generation's evaluation table (for the writer)."""
    o, s = run.cfg.optimise, run.signs
    k, c = len(run.names), len(run.constraint_names)
    t0 = time.perf_counter()
    gen = state["generation"] + 1
    pop = algorithm.ask()
    problem.next_id = state["n_evals"]
    problem.last = None
    if len(pop):
        algorithm.evaluator.eval(problem, pop)
    t_eval = time.perf_counter() - t0
    r = problem.last if problem.last is not None else BatchResult.concat([], k, c)
    X = pop.get("X") if len(pop) else np.zeros((0, len(run.bounds)))
    table = store.evaluation_table(r, X, gen, run.names, o.constraints, run.metric_senses, run.variables)
    algorithm.tell(infills=pop)

    feas = table.column("feasible").to_numpy(zero_copy_only=False).astype(bool)
    fixed_now = state["hv_map"] is None
    if state["hv_map"] is None:             # fixed once, from the feasible designs so far
        state["hv_map"] = hv_map(np.concatenate([state["feasible_seen"], r.F[feas]]), s, run.hv_ref)
        state["feasible_seen"] = (np.concatenate([state["feasible_seen"], r.F[feas]])
                                  if state["hv_map"] is None else np.zeros((0, k)))
        if state["hv_map"] is not None:
            state["hv_map"]["generation"] = gen
    state["closest"] = _closest_update(state.get("closest"), r, X, run.constraint_names, run.variables)
    before = state["archive"]["ids"]
    state["archive"] = archive_update(state["archive"], r.ids[feas], X[feas], r.F[feas], r.G[feas], gen, s)
    changed = not np.array_equal(before, state["archive"]["ids"])
    cnt = state["counts"]
    for st in r.status:
        cnt[st] += 1
    cnt["feasible"] += int(feas.sum())
    state["n_evals"] += len(r)
    state["generation"] = gen
    dt = time.perf_counter() - t0
    state["wall_s"] += dt
    state["eval_s"] += t_eval
    state["history"].append({
        "generation": gen, "evaluations": state["n_evals"], "designs": len(r),
        "feasible": int(feas.sum()), "invalid": int(sum(st == "invalid" for st in r.status)),
        "failed": int(sum(st == "failed" for st in r.status)),
        "feasible_share_total": cnt["feasible"] / max(1, state["n_evals"]),
        "hv": (None if state["hv_map"] is None
               else hypervolume(state["archive"]["F"], s, state["hv_map"]) if changed or fixed_now
               else state["history"][-1]["hv"]),                  # same front, same volume
        "front_size": len(state["archive"]["ids"]), "seconds": dt})
    return table


def _closest_update(closest: dict | None, r: BatchResult, X: np.ndarray, cnames, variables) -> dict:
    """Per constraint, the valid design evaluated so far that comes closest to meeting it (least G):
    {name: {"g", "eval_id", "design"}}, for a run whose every design is infeasible to say how far off
    it stayed."""
    closest = dict(closest or {})
    ok = np.nonzero(np.array([st == OK for st in r.status], dtype=bool))[0]
    for j, name in enumerate(cnames):
        if ok.size == 0:
            break
        i = ok[int(np.argmin(r.G[ok, j]))]
        if name not in closest or r.G[i, j] < closest[name]["g"]:
            closest[name] = {"g": float(r.G[i, j]), "eval_id": int(r.ids[i]),
                             "design": dict(zip(variables, (float(v) for v in X[i])))}
    return closest


def infeasible_summary(state: dict, constraints: dict, metric_senses: dict) -> dict | None:
    """None where a design met every constraint; else, per constraint, its rule, the best value any
    valid design reached and that design, and one sentence saying so."""
    if state["counts"]["feasible"] > 0:
        return None
    closest = state.get("closest") or {}
    per, parts = {}, []
    for name, bound in constraints.items():
        sense = metric_senses[name]
        rule = f"{name} {'>=' if sense == 'max' else '<='} {bound:g}"
        c = closest.get(name)
        if c is None:
            per[name] = {"rule": rule, "best": None, "eval_id": None, "design": None}
            parts.append(f"{rule} (no valid design)")
            continue
        best = bound - c["g"] if sense == "max" else c["g"] + bound
        per[name] = {"rule": rule, "best": best, "eval_id": c["eval_id"], "design": c["design"]}
        d = ", ".join(f"{k} {v:.4g}" for k, v in c["design"].items())
        parts.append(f"{rule} (best seen {best:.4g}, design {c['eval_id']}: {d})")
    if not parts:
        return {"message": "no valid design: every design evaluated was invalid or failed", "constraints": per}
    return {"message": "no design met the constraints: " + "; ".join(parts), "constraints": per}


def _front_frame(arc: dict, names, constraints: dict, metric_senses, source: str, variables) -> pd.DataFrame:
    n = len(arc["X"])
    X = np.asarray(arc["X"], dtype=float).reshape(n, len(variables))
    df = pd.DataFrame({"eval_id": pd.array(arc["ids"], dtype="Int64"),
                       "generation": pd.array(arc["generation"], dtype="Int64"),
                       **{v: X[:, j] for j, v in enumerate(variables)},
                       "valid": np.ones(n, dtype=bool), "feasible": np.ones(n, dtype=bool),
                       "status": [OK] * n, "rule": [None] * n, "error": [None] * n})
    for j, name in enumerate(names):
        df[name] = arc["F"][:, j]
    G = arc["G"].reshape(n, len(constraints))
    values = store.constraint_values(G, constraints, metric_senses)
    for name in constraints:
        if name not in names:
            df[name] = values[name]
    for j, name in enumerate(constraints):
        df[store.constraint_column(name)] = G[:, j]
    df["cv"] = np.clip(G, 0.0, None).sum(axis=1) if n else np.zeros(0)
    df["source"] = source
    return df


def _finalise(run: RunContext, state: dict, session_s: float) -> dict:
    """Write evaluations.*, pareto.csv, selected.json, the figures (unless not run.figures) and, last, run.json."""
    rows = store.assemble(run.out, run.table_schema)
    front, refine_info = _final_front(run, state)
    store.write_frame_csv(run.out / "pareto.csv", front)
    selected = _write_selection(run, front)
    drawn = []
    if run.figures:
        from ..io.plots import write_optimise_figures

        drawn = write_optimise_figures(front, run.names, run.senses, selected, run.out, run.variables)
    return _write_run_json(run, state, front, rows, refine_info, drawn, session_s)


def _final_front(run: RunContext, state: dict) -> tuple[pd.DataFrame, dict | None]:
    """The archive's front as pareto.csv's frame, with the refined points where optimise.refine asks for
    them; and run.json's `refine` (None without refinement)."""
    o, arc = run.cfg.optimise, state["archive"]
    front = _front_frame(arc, run.names, o.constraints, run.metric_senses, "optimiser", run.variables)
    if o.refine.points > 0 and len(arc["X"]):
        return _refined_front(run, state, front)
    if o.refine.points > 0:
        return front, {"points": o.refine.points, "note": "the front is empty: nothing to refine"}
    return front, None


def _refined_front(run: RunContext, state: dict, front: pd.DataFrame) -> tuple[pd.DataFrame, dict]:
    """The non-dominated union of the front and the refined points that were added; run.json's `refine`."""
    o, arc, names, s, m = run.cfg.optimise, state["archive"], run.names, run.signs, state["hv_map"]
    r = _refine(run, arc, m)
    added = r["added"] & np.all(np.isfinite(r["F"]), axis=1)
    extra = {"ids": np.full(int(added.sum()), -1, dtype=np.int64), "X": r["X"][added], "F": r["F"][added],
             "G": r["G"][added].reshape(int(added.sum()), len(o.constraints)),
             "generation": np.full(int(added.sum()), state["generation"], dtype=np.int64)}
    union = pd.concat([front, _front_frame(extra, names, o.constraints, run.metric_senses, "refine", run.variables)],
                      ignore_index=True)
    union.loc[union["source"] == "refine", "eval_id"] = pd.NA
    keep = nondominated(union[names].to_numpy(dtype=float) * s)
    hv_mine_after = hypervolume(union[names].to_numpy(dtype=float)[keep], s, m)
    front = union.iloc[keep].reset_index(drop=True)
    info = {"points": o.refine.points, "max_iter": o.refine.max_iter,
            "hv_before": r["hv_before"], "hv_after": r["hv_after"],
            "hv_reference_point": r["ref_point"],
            "hv_before_run_map": None if m is None else hypervolume(arc["F"], s, m),
            "hv_after_run_map": None if m is None else hv_mine_after,
            "added": int(added.sum()), "kept_on_front": int((front["source"] == "refine").sum()),
            "per_point": [{**dict(zip(run.variables, x)), "kkt": kk, "added": bool(a),
                           "status": st, **{n: f for n, f in zip(names, fv)}}
                          for x, fv, kk, a, st in zip(r["X"], r["F"], r["kkt"], r["added"], r["status"])]}
    return front, info


def _write_selection(run: RunContext, front: pd.DataFrame) -> dict:
    """The knee, the ASF choice and the representatives of the front: representatives.csv and
    selected.json written; returns selected.json's content."""
    from ..io.results import write_json

    o, names = run.cfg.optimise, run.names
    weights = o.select.weights or [1.0] * len(names)
    choice = select(front[names].to_numpy(dtype=float), run.signs, weights, o.select.representatives)
    reps = front.iloc[choice["representatives"]].copy()
    reps.insert(0, "pareto_row", choice["representatives"])
    reps.insert(1, "role", ["knee" if i == choice["knee"] else "asf" if i == choice["asf"] else "spread"
                            for i in choice["representatives"]])
    store.write_frame_csv(run.out / "representatives.csv", reps)
    selected = {"objectives": names, "senses": run.senses, "weights": list(weights),
                "knee": _selected_entry(run, front, choice["knee"],
                                        "pymoo HighTradeoffPoints on the front normalised to [0, 1]"),
                "knee_note": choice["knee_note"], "high_tradeoff_rows": choice["high_tradeoff"],
                "asf": _selected_entry(run, front, choice["asf"],
                                       "pymoo ASF with weights 1/w on the front normalised to [0, 1]"),
                "representative_rows": choice["representatives"],
                "representatives_method": "greedy farthest-point on the front normalised to [0, 1], from the knee "
                                          "and the ASF choice"}
    write_json(run.out / "selected.json", selected)
    return selected


def _selected_entry(run: RunContext, front: pd.DataFrame, i, method: str) -> dict | None:
    """One chosen row of the front with its full analyse metrics (None: no such row)."""
    if i is None:
        return None
    row = front.iloc[i]
    x = [float(row[v]) for v in run.variables]
    eid = row["eval_id"]
    return {"method": method, "pareto_row": int(i), "eval_id": None if pd.isna(eid) else int(eid),
            "source": row["source"], "design": dict(zip(run.variables, x)),
            "objectives": {n: float(row[n]) for n in run.names}, "analysis": _analysed(run.cfg, run.obj, x)}


def _hypervolume_record(state: dict) -> dict:
    """run.json's `hypervolume`: the final value, one entry a generation and the map."""
    m = state["hv_map"]
    return {"final": state["history"][-1]["hv"] if state["history"] else None,
            "per_generation": [{"generation": h["generation"], "evaluations": h["evaluations"],
                                "hv": h["hv"], "front_size": h["front_size"],
                                "feasible": h["feasible"], "designs": h["designs"]}
                               for h in state["history"]],
            "map": None if m is None else {
                "offset_min_form": m["offset"], "scale": m["scale"], "reference": m["reference"],
                "reference_normalised": m["reference_normalised"], "source": m["source"],
                "fixed_at_generation": m["generation"],
                "rule": "z = (F * s - offset) / scale, s = +1 for min and -1 for max objectives; "
                        "pymoo HV with the normalised reference point"},
            "of": "the feasible non-dominated designs of all evaluations so far"}


def _write_run_json(run: RunContext, state: dict, front: pd.DataFrame, rows, refine_info: dict | None,
                    drawn, session_s: float) -> dict:
    """run.json (written last: its `complete` says the folder is whole); returns its content."""
    from ..io.results import write_json

    o, out, names, variables = run.cfg.optimise, run.out, run.names, run.variables
    n = max(1, state["n_evals"])
    result = {
        "command": "hdopt optimise", "complete": True, "versions": versions(),
        "config": state["config"], "config_hash": state["config_hash"],
        "config_hash_covers": "the config without optimise.parallel",
        "seed": o.seed, "algorithm": o.algorithm, "pop_size": o.pop_size,
        "generations": state["generation"], "evaluations": state["n_evals"], "evaluation_rows": rows,
        "counts": state["counts"], "evaluator": state.get("evaluator"),
        "resubmitted_batches": state.get("resubmitted", 0),
        "objectives": names, "senses": run.senses, "constraints": dict(o.constraints),
        "variables": dict(zip(variables, run.bounds)),
        "wall_time_s": state["wall_s"], "evaluation_time_s": state["eval_s"],
        "ms_per_evaluation": 1e3 * state["eval_s"] / n, "sessions": state["sessions"],
        "last_session_s": session_s,
        "hypervolume": _hypervolume_record(state),
        "front_size": len(front),
        "front_diagnostics": front_diagnostics(front[names].to_numpy(dtype=float), names,
                                               front[variables].to_numpy(dtype=float),
                                               dict(zip(variables, run.bounds)), run.senses),
        "refine": refine_info,
        "infeasible": infeasible_summary(state, dict(o.constraints), run.metric_senses),
        "files": ["evaluations.parquet", "evaluations.csv", "pareto.csv", "representatives.csv", "selected.json",
                  *[p.name for p in drawn], "run.json", store.CHECKPOINT,
                  *([store.PREVIOUS] if (out / store.PREVIOUS).exists() else [])],
    }
    write_json(out / "run.json", result)
    return result
