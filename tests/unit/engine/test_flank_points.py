"""The flank points of the engine (Batch.flank_points): returned as a frozen FlankPoints that the pipeline
passes to Batch.contacts, not left on the batch; the extra-piece map the derivatives need is in the record."""
import dataclasses

import numpy as np
import pytest
from conftest import cached_analysis

from hdopt.engine.batch import Batch, FlankPoints, Shared


@pytest.fixture(scope="module")
def recorded():
    a = cached_analysis("seed_base")
    b = Batch(Shared(a.numerics, a.design.z_f), [a.tooth], [a.design], record=True)
    b.run()
    return b


def test_the_run_leaves_no_flank_point_attributes(recorded):
    for name in ("extra_piece", "FSRC", "FP", "L"):
        assert not hasattr(recorded, name)


def test_flank_points_are_returned_frozen_and_consistent(recorded):
    b = recorded
    F = b.flank_points(b.rec["P"])
    assert isinstance(F, FlankPoints)
    with pytest.raises(dataclasses.FrozenInstanceError):
        F.u = F.u
    assert F.u.shape == F.src.shape
    finite = np.isfinite(F.u)
    assert np.all(np.diff(np.where(finite, F.u, np.inf), axis=1)[finite[:, 1:]] > 0)   # rows ascending
    assert np.all(F.src[~finite] == -1) and np.all(F.src[finite] >= 0)
    np.testing.assert_array_equal(F.extra_piece, b.rec["extra_piece"])


def test_the_record_maps_piece_ends_to_their_pieces(recorded):
    b = recorded
    ep, P = b.rec["extra_piece"], b.rec["P"]
    assert ep.shape == (b.nd, 2 + 2 * np.bincount(P["gid"]).max())
    assert np.all(ep[:, :2] == -1)
    used = ep >= 0
    assert np.all(P["gid"][ep[used]] == np.nonzero(used)[0])            # each its own design's piece
    assert np.array_equal(np.sort(ep[:, 2::2][ep[:, 2::2] >= 0]), np.arange(len(P["gid"])))
    np.testing.assert_array_equal(ep[:, 2::2], ep[:, 3::2])              # a piece's lo and hi columns
