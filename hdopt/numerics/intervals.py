"""Measures of unions of intervals (the zone lengths of MODEL.md §5 are such measures), with the measure's
derivative as the intervals' ends move."""
from __future__ import annotations

import numpy as np


def union_intervals(intervals) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted((min(i), max(i)) for i in intervals):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(float(a), float(b)) for a, b in out]


def measure_covered(intervals, k: int, grads=None, tol: float = 0.0):
    """Measure of the points covered by at least k of the closed intervals (a, b), a <= b; with grads
    (len(intervals), 2, n): d(a, b)/dp of each interval's ends, (measure, its d/dp (n,)).

    Ends that coincide within tol and are of one kind (starts, or ends) move together: a group of m of them
    at x, with c other intervals strictly covering x, changes the measure by its motion when c < k <= c + m.
    """
    events = sorted([(a, 1) for a, _ in intervals] + [(b, -1) for _, b in intervals])
    total, depth, last = 0.0, 0, None
    for x, step in events:
        if depth >= k and last is not None:
            total += x - last
        depth += step
        last = x
    if grads is None:
        return float(total)
    return float(total), _measure_grad(intervals, np.asarray(grads, float), k, tol)


def _measure_grad(intervals, grads, k: int, tol: float) -> np.ndarray:
    """d/dp (n,) of `measure_covered`'s measure; grads (len(intervals), 2, n)."""
    pts = []
    for (a, b), (ga, gb) in zip(intervals, grads):
        pts.append((a, -1, ga))
        pts.append((b, +1, gb))
    total = np.zeros(grads.shape[-1])
    used = [False] * len(pts)
    for i, (x, kind, g) in enumerate(pts):
        if used[i]:
            continue
        group = [j for j, (y, kd, _) in enumerate(pts) if kd == kind and abs(y - x) <= tol]
        for j in group:
            used[j] = True
        owners = {j // 2 for j in group}
        c = sum(1 for n, (a, b) in enumerate(intervals) if n not in owners and a + tol < x < b - tol)
        if c < k <= c + len(group):
            total += kind * g
    return total
