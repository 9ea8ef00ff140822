"""Front diagnostics (MODEL.md §8): does the front trade, or do its objectives say one thing twice, and does
the box decide where its designs sit?

    d = front_diagnostics(F, names, X, {"rho_a": (0.45, 0.85), ...}, senses)     # JSON-able dict

- `spearman` {objective: {objective: rho}}: the pairwise Spearman rank correlations of the objectives on
  the front (pandas' rank correlation; average ranks for ties). A constant objective has none: null.
- `eigen_shares`: the eigenvalues of that correlation matrix (of the non-constant objectives) over their
  sum, descending; `effective_dimension`: how many of them make 95 % of the sum (the principal components
  of the rank-transformed objectives needed for 95 % of their variance). 1: the front is one curve.
- `at_bounds` {variable: {"lower": share, "upper": share}}: the share of the front designs within 2 % of
  the box width of each bound.
- `warnings` [text]: two objectives beyond |rho| 0.95; a variable at a bound on more than a quarter of the
  front; a front too small, a constant objective, a single objective (what cannot be told, and why).
- `summary`: one line of the effective dimension and the largest |rho|.

Values in objective units and senses as run.json has them; nothing here reads or writes a file.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

REDUNDANT_RHO = 0.95           # |rho| beyond this: the two objectives rank the front alike (or in reverse)
VARIANCE_SHARE = 0.95          # the effective dimension: components needed for this share of the variance
BOUND_BAND = 0.02              # a design within this share of the box width of a bound is at the bound
BOUND_SHARE = 0.25             # more than this share of the front at a bound: the box decides
MIN_DESIGNS = 3                # rank correlations of fewer designs say nothing (two are always +-1)


def front_diagnostics(F, names: Sequence[str], X, variables: Mapping[str, Sequence[float]],
                      senses: Sequence[str] | None = None) -> dict:
    """The diagnostics of a front: F (n, k) its objective values in the order of names, X (n, v) its
    variables' values in the order of variables ({name: (lower, upper)}, the box), senses ('min' | 'max'
    per objective; only the warnings' wording uses them). ValueError for arrays that do not fit the names
    or hold non-finite values, or a box without width."""
    names, var_names = [str(n) for n in names], [str(v) for v in variables]
    F, X = _table(F, names, "objective"), _table(X, var_names, "variable")
    if len(F) != len(X):
        raise ValueError(f"{len(F)} rows of objectives but {len(X)} rows of variables: one row a front design")
    if senses is not None and (len(senses) != len(names) or set(senses) - {"min", "max"}):
        raise ValueError(f"senses {list(senses)}: one 'min' or 'max' per objective ({len(names)})")
    bounds = {}
    for v, b in variables.items():
        lo, hi = (float(x) for x in b)
        if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
            raise ValueError(f"variable {v}: bounds {list(b)} are not a box (need finite lower < upper)")
        bounds[str(v)] = (lo, hi)
    n, k = F.shape
    warnings: list[str] = []
    at_bounds = _at_bounds(X, bounds, warnings)
    out = {"designs": n, "spearman": {a: {b: None for b in names} for a in names}, "effective_dimension": None,
           "eigen_shares": [], "at_bounds": at_bounds, "warnings": warnings, "summary": None,
           "thresholds": {"redundant_abs_rho": REDUNDANT_RHO, "variance_share": VARIANCE_SHARE,
                          "bound_band_of_width": BOUND_BAND, "bound_share": BOUND_SHARE}}
    if n == 0:
        warnings.insert(0, "the front is empty: there is nothing to diagnose")
        out["summary"] = "no front designs"
        return out
    if n < MIN_DESIGNS:
        warnings.insert(0, f"a front of {n} design{'s' if n > 1 else ''} is too small to tell whether its "
                           f"objectives trade (rank correlations need {MIN_DESIGNS} or more)")
        out["summary"] = f"{n} front design{'s' if n > 1 else ''}: too few for rank correlations"
        return out
    constant = [j for j in range(k) if np.ptp(F[:, j]) == 0.0]
    live = [j for j in range(k) if j not in constant]
    rho = pd.DataFrame(F[:, live], columns=[names[j] for j in live]).corr(method="spearman").to_numpy()
    rho = np.clip(rho, -1.0, 1.0)
    for a, ja in enumerate(live):
        for b, jb in enumerate(live):
            out["spearman"][names[ja]][names[jb]] = 1.0 if a == b else float(rho[a, b])
    notes = [f"{names[j]} is the same on every front design ({F[0, j]:.6g}): its rank correlation is undefined "
             f"(null) and it is left out of the effective dimension" for j in constant]
    if k == 1:
        notes.append(f"one objective only ({names[0]}): there is no trade-off between objectives to diagnose")
    pairs = []
    for a in range(len(live)):
        for b in range(a + 1, len(live)):
            r = float(rho[a, b])
            pairs.append((abs(r), names[live[a]], names[live[b]], r))
            if abs(r) > REDUNDANT_RHO:
                notes.append(_redundant(names, senses, live[a], live[b], r))
    warnings[:0] = notes
    if live:
        ev = np.clip(np.linalg.eigvalsh(rho), 0.0, None)[::-1]
        shares = ev / ev.sum()
        out["eigen_shares"] = [float(s) for s in shares]
        out["effective_dimension"] = int(np.searchsorted(np.cumsum(shares), VARIANCE_SHARE - 1e-12) + 1)
    else:
        out["effective_dimension"] = 0
    d = out["effective_dimension"]
    text = f"effective dimension {d} of {k} objective{'s' if k > 1 else ''}"
    if pairs:
        top = max(pairs)
        text += f"; largest |ρ| {top[0]:.4f} ({top[1]}, {top[2]})"
    out["summary"] = text
    return out


def _table(A, names: list[str], what: str) -> np.ndarray:
    A = np.asarray(A, dtype=float)
    if A.ndim == 1 and len(names) == 1:
        A = A[:, None]
    if A.ndim != 2 or A.shape[1] != len(names):
        raise ValueError(f"{what} values of shape {A.shape} do not fit the {len(names)} {what} names {names}")
    if len(set(names)) != len(names):
        raise ValueError(f"{what} names {names} repeat")
    bad = [names[j] for j in range(A.shape[1]) if not np.all(np.isfinite(A[:, j]))]
    if bad:
        raise ValueError(f"{what} {', '.join(bad)}: non-finite values on the front")
    return A


def _at_bounds(X: np.ndarray, bounds: dict, warnings: list[str]) -> dict:
    out = {}
    for j, (v, (lo, hi)) in enumerate(bounds.items()):
        band = BOUND_BAND * (hi - lo)
        if len(X) == 0:
            out[v] = {"lower": None, "upper": None}
            continue
        share = {"lower": float(np.mean(X[:, j] <= lo + band)), "upper": float(np.mean(X[:, j] >= hi - band))}
        out[v] = share
        for side, s in share.items():
            if s > BOUND_SHARE:
                warnings.append(f"{v} sits at its {side} bound on {100 * s:.0f} % of the front: the box, not "
                                f"the physics, decides it")
    return out


def _redundant(names, senses, a: int, b: int, r: float) -> str:
    """The warning of two objectives beyond |rho| 0.95: better together (one adds nothing) or, by their
    senses, one better where the other is worse (the front along them is one trade-off curve)."""
    head = f"{names[a]} and {names[b]} rank the front {'alike' if r > 0 else 'in reverse order'} (ρ = {r:.4f}"
    if senses is None:
        return f"{head}): either one decides the other"
    if r * (1 if senses[a] == senses[b] else -1) > 0:
        return f"{head}): one of them adds nothing"
    return (f"{head}; {names[a]} is {senses[a]}imised, {names[b]} {senses[b]}imised): the front trades them along "
            f"one curve, and either one decides the other")


def from_run(run: dict, front: pd.DataFrame) -> dict:
    """The diagnostics of a run folder's front: pareto.csv's designs, the objectives, senses and box of
    run.json (its `variables`, else its config's). KeyError names what is missing."""
    names, senses = list(run["objectives"]), list(run["senses"])
    box = run.get("variables") or _box_of_config(run["config"])
    missing = [c for c in (*box, *names) if c not in front.columns]
    if missing:
        raise KeyError(f"pareto.csv has no column {', '.join(missing)}")
    return front_diagnostics(front[names].to_numpy(dtype=float), names, front[list(box)].to_numpy(dtype=float),
                             box, senses)


def _box_of_config(config: dict) -> dict:
    from ..config import load_config

    return {name: b for name, (_, b) in load_config(config).variables().items()}
