"""Tools on a front: the non-dominated filter (moocore), the hypervolume and its fixed map, the run's
feasible archive, and the designs a person reads it by (the knee, the ASF choice, the representatives)."""
from __future__ import annotations

import warnings

import numpy as np

HV_MARGIN = 0.1                      # default reference point: 10 % beyond the first generation's worst


# ------------------------------------------------------------------------------ front and hypervolume
def nondominated(Fm: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of Fm (minimisation); equal rows do not dominate each other."""
    if len(Fm) == 0:
        return np.zeros(0, dtype=int)
    import moocore

    return np.nonzero(moocore.is_nondominated(Fm, keep_weakly=True))[0]


def hv_map(F_feasible: np.ndarray, s: np.ndarray, reference: np.ndarray | None) -> dict | None:
    """The affine map of the objectives (minimisation form) and the reference point, from feasible designs:
    None until there are two or more that differ; an objective without a range gets 1e-3 of its size."""
    if len(F_feasible) < 2:
        return None
    Fm = F_feasible * s
    lo, hi = Fm.min(axis=0), Fm.max(axis=0)
    scale = hi - lo
    if not np.any(scale > 0):
        return None
    scale = np.where(scale > 0, scale, np.maximum(np.abs(lo), 1.0) * 1e-3)
    ref = np.full(len(s), 1.0 + HV_MARGIN) if reference is None else (reference * s - lo) / scale
    return {"offset": lo, "scale": scale, "reference_normalised": ref, "reference": (lo + ref * scale) * s,
            "source": "feasible designs of the first generations" if reference is None else "config"}


def hypervolume(F: np.ndarray, s: np.ndarray, m: dict | None) -> float:
    """HV of F (objective units and senses) under the map m; 0 without points or a map."""
    if m is None or len(F) == 0:
        return 0.0
    from pymoo.indicators.hv import HV

    Z = (F * s - m["offset"]) / m["scale"]
    return float(HV(ref_point=m["reference_normalised"]).do(Z))


def archive_update(arc: dict, ids, X, F, G, gen, s) -> dict:
    """The feasible non-dominated set of arc and the new feasible designs (arc's rows first, then the new
    ones, each in their order). moocore's non-dominated filter on the union: the archive is its own front,
    so this is the new designs against it and each other, and the archive against them."""
    keep = nondominated(np.concatenate([arc["F"], F]) * s)
    gens = np.full(len(ids), gen, dtype=np.int64)
    return {key: np.concatenate([arc[key], new])[keep]
            for key, new in (("ids", ids), ("X", X), ("F", F), ("G", G), ("generation", gens))}


def empty_archive(k: int, c: int, v: int = 3) -> dict:
    return {"ids": np.zeros(0, dtype=np.int64), "X": np.zeros((0, v)), "F": np.zeros((0, k)),
            "G": np.zeros((0, c)), "generation": np.zeros(0, dtype=np.int64)}


# ----------------------------------------------------------------------------------- selection
def normalised_front(F: np.ndarray, s: np.ndarray) -> np.ndarray:
    Fm = F * s
    lo, hi = Fm.min(axis=0), Fm.max(axis=0)
    return (Fm - lo) / np.where(hi > lo, hi - lo, 1.0)


def spread(Z: np.ndarray, k: int, start: list[int]) -> list[int]:
    """k rows of Z spread over it: the rows `start` first, then greedy farthest-point (each next row the one
    farthest, in Euclidean distance, from those chosen; the lowest row on ties). From row 0 if start is
    empty."""
    n = len(Z)
    chosen = list(dict.fromkeys(start))[:k] or ([0] if n and k else [])
    if not chosen:
        return []
    d = np.min(np.linalg.norm(Z[:, None, :] - Z[None, chosen, :], axis=2), axis=1)
    while len(chosen) < min(k, n):
        i = int(np.argmax(d))
        if d[i] <= 0.0:                        # the rest repeat chosen points
            break
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(Z - Z[i], axis=1))
    return chosen


def select(F: np.ndarray, s: np.ndarray, weights, representatives: int = 0) -> dict:
    """Rows of the front: the knee (pymoo HighTradeoffPoints), the ASF choice for weights and
    `representatives` rows spread over the front normalised to [0, 1] (`spread`, from the knee and the
    ASF choice)."""
    from pymoo.decomposition.asf import ASF

    with warnings.catch_warnings():              # pymoo 0.6.2 imports scipy.spatial.ckdtree (deprecated)
        warnings.filterwarnings("ignore", message=r".*scipy\.spatial\.ckdtree.*", category=DeprecationWarning)
        from pymoo.mcdm.high_tradeoff import HighTradeoffPoints

    n = len(F)
    out = {"knee": None, "high_tradeoff": [], "asf": None, "knee_note": None, "representatives": []}
    if n == 0:
        out["knee_note"] = "the front is empty"
        return out
    Z = normalised_front(F, s)
    w = np.asarray(weights, dtype=float)
    out["asf"] = int(np.argmin(ASF().do(Z, 1.0 / w)))
    out["representatives"] = spread(Z, representatives, [out["asf"]])
    if n < 3:
        out["knee_note"] = f"a front of {n} point(s) has no trade-off to measure"
        return out
    with warnings.catch_warnings(), np.errstate(all="ignore"):   # pymoo divides by zero gains on purpose
        warnings.simplefilter("ignore")
        rows = HighTradeoffPoints().do(Z)
    if rows is None or len(np.atleast_1d(rows)) == 0:
        out["knee_note"] = "pymoo found no high trade-off point (no outlier of the trade-off)"
        return out
    rows = sorted(int(i) for i in np.atleast_1d(rows))
    out["high_tradeoff"] = rows
    out["knee"] = min(rows, key=lambda i: (float(np.linalg.norm(Z[i])), i))
    out["representatives"] = spread(Z, representatives, [out["knee"], out["asf"]])
    return out
