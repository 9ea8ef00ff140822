"""Measures of unions of intervals (the zone lengths of MODEL.md §5 are such measures)."""
from __future__ import annotations


def union_intervals(intervals) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted((min(i), max(i)) for i in intervals):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(float(a), float(b)) for a, b in out]


def measure_covered(intervals, k: int) -> float:
    """Measure of the points covered by at least k of the closed intervals."""
    events = sorted([(a, 1) for a, _ in intervals] + [(b, -1) for _, b in intervals])
    total, depth, last = 0.0, 0, None
    for x, step in events:
        if depth >= k and last is not None:
            total += x - last
        depth += step
        last = x
    return float(total)
