"""Sorts and searches of many small sorted groups at once, element for element numpy's own (np.lexsort,
np.searchsorted), in a fraction of its time where the data is already sorted in part: a search within
each element's own group, the merge of new elements into a sorted base, a sort whose groups are small."""
from __future__ import annotations

import numpy as np


def group_searchsorted(values, start, count, q, group, side: str = "right"):
    """np.searchsorted(values[start[g]:start[g] + count[g]], q, side) of every query q in its group g,
    all at once: a bisection a round over all queries (values ascending within each group)."""
    q, group = np.asarray(q), np.asarray(group)
    lo = np.zeros(q.shape, dtype=np.int64)
    hi = np.asarray(count)[group].astype(np.int64)
    base = np.asarray(start)[group]
    right = side == "right"
    for _ in range(int(hi.max(initial=0)).bit_length()):
        mid = (lo + hi) >> 1
        v = np.take(values, base + np.minimum(mid, np.maximum(hi - 1, 0)), mode="clip")
        up = (v <= q if right else v < q) & (mid < hi)
        lo, hi = np.where(up, mid + 1, lo), np.where(up, hi, mid)
    return lo


def merged_order(n_base: int, new, before):
    """The permutation that sorts the concatenation [base, new elements] of a sorted base of n_base
    elements and new ones: `new`, the new elements' order (their indices after the base's, sorted), and
    before[j], how many elements of the base go before the j-th of them (nondecreasing; ties: the base
    first). It is np.lexsort of the concatenation's keys, without sorting the base again."""
    before = np.asarray(before, dtype=np.int64)
    at_new = before + np.arange(len(before))
    order = np.empty(n_base + len(before), dtype=np.int64)
    is_new = np.zeros(len(order), dtype=bool)
    is_new[at_new] = True
    order[at_new] = n_base + np.asarray(new, dtype=np.int64)
    order[~is_new] = np.arange(n_base)
    return order


SMALL = 4096        # elements below which a sort of small groups is np.lexsort's own


def lexsort_small_groups(minor, major, most: int = 8):
    """np.lexsort((minor, major)) (stable) where the groups of equal major are small: a stable sort of the
    integers major, then an odd-even transposition sort within each group (a pass per element of the
    largest group). Fewer than SMALL elements, or groups larger than `most`: np.lexsort itself."""
    minor, major = np.asarray(minor), np.asarray(major)
    if len(major) < SMALL:                                  # a few vectorised calls more than it saves
        return np.lexsort((minor, major))
    order = np.argsort(major, kind="stable")
    m = major[order]
    inner = np.flatnonzero(m[1:] == m[:-1])                 # order[i], order[i + 1] in one group
    if inner.size == 0:
        return order
    first = np.r_[True, inner[1:] != inner[:-1] + 1]        # the first pair of each group
    size = np.diff(np.r_[np.flatnonzero(first), len(inner)]).max() + 1
    if size > most or np.isnan(minor).any():
        return np.lexsort((minor, major))
    at = np.arange(len(inner))
    parity = (at - np.maximum.accumulate(np.where(first, at, 0))) % 2
    pairs = (inner[parity == 0], inner[parity == 1])
    w = minor[order]
    for p in range(size):
        i = pairs[p % 2]
        swap = i[w[i] > w[i + 1]]
        order[swap], order[swap + 1] = order[swap + 1], order[swap]
        w[swap], w[swap + 1] = w[swap + 1], w[swap]
    return order

