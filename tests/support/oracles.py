"""Oracles for `Objectives`: its values and derivatives worked out another way, to check its one evaluate
(the engine on many designs at once) and its one jacobian against.

    evaluate_each(obj, X)      each design a batch of one: `analyse` and `flat_metrics` (the numbers of
                               `hdopt analyse`), the smooth variants per design (`smooth_metrics`); with
                               robust metrics (`x@p5`) `obj.evaluate` of each design alone
    evaluate_casadi(obj, X)    the values of the CasADi graphs (`derivatives.batch_grad`) instead of the engine's
    jacobian_each(obj, X)      `obj.jacobian` of each design alone (no design's derivatives depend on the others
                               in its batch)
    engine_errors(ev)          the designs the engine raised an unexpected error on ({i: rule})
"""
from __future__ import annotations

import numpy as np

from hdopt.engine.analysis import analyse
from hdopt.engine.backlash import soft_extreme
from hdopt.errors import InvalidDesign
from hdopt.metrics import METRIC, SUMMARY_METRICS, UM_PER_MM, flat_metrics
from hdopt.problem.objectives import Evaluation


def analysis_of(obj, x):
    """(the Analysis of design x of obj's variables, None) or (None, rule); never raises for a bad design."""
    if not np.all(np.isfinite(x)):
        return None, "not_finite"
    try:
        a = analyse(obj.design(x), obj.numerics, profiles=obj._profiles)
    except InvalidDesign as exc:
        return None, exc.rule
    for prof in ("fitted", "given"):
        if prof in obj._profiles and getattr(a, f"{prof}_cs") is None:
            err = getattr(a, f"{prof}_error")
            return None, err.rule if err else f"{prof}_missing"
    return a, None


def smooth_elements(result) -> list[tuple[float, float, str]]:
    """The local least gaps one design's smooth margin is made of (a BacklashResult's): each refined local
    minimum and end of engagement beyond the walls, and the margin itself where it is a grid value or there
    are none (the engine's, all designs at once: `backlash.smooth_margin_elements`)."""
    els = [(v, x, k) for v, x, k, counted in result.minima if counted]
    m = result.margin
    if m.kind == "grid" or not els:
        els.append((m.value, m.phi1, m.kind))
    return els


def smooth_metrics(result, tau: float) -> dict[str, float]:
    """One design's smooth backlash maximum (log-sum-exp over the engaged pairs) and interference margin
    (log-sum-exp minimum over `smooth_elements`), mm, tau in mm."""
    p = result.pairs
    return {"max": soft_extreme(p.backlash[p.engaged], tau, "max")[0],
            "margin": soft_extreme([v for v, _, _ in smooth_elements(result)], tau, "min")[0]}


def flat_values(obj, a) -> dict:
    """`flat_metrics` of an analysis, with the smooth variants where obj smooths (optimise.smoothing_um)."""
    flat = flat_metrics(a)
    if obj.smoothing_um > 0.0:
        for prof in obj._profiles:
            for short, v in smooth_metrics(a.backlash[prof], obj.smoothing_um / UM_PER_MM).items():
                name = SUMMARY_METRICS[short]
                flat[f"{prof}_{name}"] = v * METRIC[name].scale
    return flat


def evaluate_each(obj, X) -> Evaluation:
    """obj.evaluate's F, G, valid, rule, design by design: each its own `analyse` (a batch of one of the
    engine, in its full mode); with robust metrics each design's own `obj.evaluate`."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if obj.robust:
        parts = [obj.evaluate(x[None, :]) for x in X]
        return Evaluation(np.concatenate([p.F for p in parts]).reshape(len(X), len(obj.specs)),
                          np.concatenate([p.G for p in parts]).reshape(len(X), len(obj.constraint_specs)),
                          np.concatenate([p.valid for p in parts]).astype(bool), [r for p in parts for r in p.rule])
    F, G, valid, rule = obj._empty(len(X))
    for i, x in enumerate(X):
        a, why = analysis_of(obj, x)
        if a is None:
            rule[i] = why
            continue
        flat = flat_values(obj, a)
        obj._put_row(i, lambda s, flat=flat: flat[f"{s.profile}_{s.metric}" if s.profile else s.metric],
                     F, G, valid, rule)
    return Evaluation(F, G, valid, rule)


def evaluate_casadi(obj, X) -> Evaluation:
    """obj.evaluate with the values of the CasADi graphs (`derivatives.batch_grad`, the CS held where it is)
    in place of the engine's: the second backend of one formulation; robust metrics with the same sigma_lin."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    F, G, valid, rule = obj._empty(len(X))

    def put(i, j, m):
        rates = obj.field_rates(X[i], obj.tolerance_keys) if obj.robust else None
        obj._put_row(i, lambda s: m[s.key][0][j], F, G, valid, rule, lambda s: obj.spread(m[s.key][1][j], rates))

    obj._recorded(X, put, rule, fixed_cs=True, keys=[s.key for s in obj.specs + obj.constraint_specs])
    return Evaluation(F, G, valid, rule)


def jacobian_each(obj, X) -> np.ndarray:
    """obj.jacobian, each design a batch of one."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    return np.concatenate([obj.jacobian(x[None, :]) for x in X]) if len(X) else obj.jacobian(X)


def engine_errors(ev: Evaluation) -> dict:
    """The designs of an evaluation the engine raised an error it does not expect on ({i: rule})."""
    return {i: r for i, r in enumerate(ev.rule) if isinstance(r, str) and r.startswith("engine_error")}
