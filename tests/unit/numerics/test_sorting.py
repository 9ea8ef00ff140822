"""numerics.sorting: the group searches, the merge and the sort of small groups are numpy's searchsorted
and lexsort, element for element, ties included."""
import numpy as np
import pytest

from hdopt.numerics.sorting import group_searchsorted, lexsort_small_groups, merged_order


@pytest.mark.parametrize("side", ["left", "right"])
def test_group_searchsorted_is_searchsorted_within_each_group(side):
    rng = np.random.default_rng(7)
    count = rng.integers(0, 70, 400)
    count[:5] = (0, 1, 2, 64, 0)                                 # empty groups, and one of a power of two
    start = np.cumsum(count) - count
    # coarse values, so that queries often equal a value (the ties that `side` decides)
    values = np.concatenate([np.sort(rng.integers(0, 30, c)) * 0.5 for c in count])
    group = rng.integers(0, len(count), 5000)
    q = rng.integers(-2, 34, 5000) * 0.5
    got = group_searchsorted(values, start, count, q, group, side=side)
    want = [np.searchsorted(values[start[g]:start[g] + count[g]], x, side=side) for g, x in zip(group, q)]
    assert np.array_equal(got, want)
    assert group_searchsorted(values, start, count, q[:0], group[:0]).size == 0


def test_merged_order_is_the_lexsort_of_the_concatenation():
    rng = np.random.default_rng(8)
    nd, grid = 40, np.linspace(-1.0, 1.0, 31)
    G, ph = np.repeat(np.arange(nd), len(grid)), np.tile(grid, nd)                    # the sorted base
    gn = rng.integers(0, nd, 900)
    pn = np.where(rng.random(900) < 0.2, rng.choice(grid, 900), rng.uniform(-1.0, 1.0, 900))  # ties too
    pn[:50] = pn[50:100]                                         # new elements equal to each other
    gn[:50] = gn[50:100]
    new = np.lexsort((pn, gn))
    order = merged_order(len(G), new, gn[new] * len(grid) + np.searchsorted(grid, pn[new], side="right"))
    assert np.array_equal(order, np.lexsort((np.r_[ph, pn], np.r_[G, gn])))
    assert np.array_equal(merged_order(5, new[:0], new[:0]), np.arange(5))


def test_lexsort_small_groups_is_lexsort():
    rng = np.random.default_rng(9)
    for size in (1, 2, 4, 8, 9):                                  # 9: larger than `most`, numpy's own
        n = 12000 // size                                          # groups of 1 to `size` elements
        major = rng.permutation(10 ** 6)[:n].repeat(rng.integers(1, size + 1, n))
        rng.shuffle(major)
        minor = rng.integers(0, 5, len(major)) * 0.25               # many exact ties within groups
        assert np.array_equal(lexsort_small_groups(minor, major), np.lexsort((minor, major)))
    minor[3] = np.nan
    assert np.array_equal(lexsort_small_groups(minor, major), np.lexsort((minor, major)))
    assert lexsort_small_groups(np.zeros(0), np.zeros(0, dtype=int)).size == 0
    assert np.array_equal(lexsort_small_groups(minor[:100], major[:100]), np.lexsort((minor[:100], major[:100])))
