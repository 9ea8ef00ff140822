"""numerics.indexing: the flat-index gathers are numpy's fancy index and nonzero, element for element."""
import numpy as np

from hdopt.numerics.indexing import nonzero2, take2


def test_take2_and_nonzero2_are_numpys():
    rng = np.random.default_rng(4)
    for shape in ((1, 7), (61, 4096), (5, 1), (300, 13)):
        a = rng.normal(size=shape)
        mask = rng.random(shape) < 0.3
        r, c = np.nonzero(mask)
        r2, c2 = nonzero2(mask)
        assert np.array_equal(r, r2) and np.array_equal(c, c2)
        assert np.array_equal(take2(a, r2, c2), a[r, c])
        rows = rng.integers(0, shape[0], 50)
        cols = rng.integers(0, shape[1], 50)
        assert np.array_equal(take2(a, rows, cols), a[rows, cols])
        assert np.array_equal(take2(a, rows, 0), a[rows, 0])
        view = np.broadcast_to(a[:1], shape)                # a broadcast view: numpy's semantics still
        assert np.array_equal(take2(view, rows, cols), view[rows, cols])
    assert nonzero2(np.zeros((3, 4), dtype=bool))[0].size == 0
