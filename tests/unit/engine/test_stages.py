"""The engine in stages (engine.batch's pipeline): each stage a function of the batch's designs and the
records before it, returning a frozen record; the pipeline is those calls in order, its result one keyed
metrics result, and what the derivatives need a typed record; nothing is set on an engine object after its
constructor."""
import dataclasses

import numpy as np
import pytest
from conftest import cached_analysis

from hdopt.engine.backlash import ProfileBacklash, profile_backlash
from hdopt.engine.batch import Batch, BatchResult, Record
from hdopt.engine.conjugate import PieceTable, ZoneTable, contact_pieces, zones
from hdopt.engine.contacts import ContactTable, FlankPoints, contacts, flank_points
from hdopt.engine.gaps import ExactGap, SampledGap
from hdopt.engine.grid import Designs, Shared
from hdopt.engine.profiles import Profiles, cs_profiles

PROFILES = ("conjugate", "fitted")


@pytest.fixture(scope="module")
def staged():
    """The seed design's stages called one by one, and the pipeline's result."""
    a = cached_analysis("seed_base")
    shared = Shared(a.numerics, a.design.z_f)
    res = Batch(shared, [a.tooth], [a.design], record=True, profiles=PROFILES).run()
    ds = Designs(shared, [a.tooth], [a.design])
    P = contact_pieces(ds)
    F = flank_points(ds, P)
    C = contacts(ds, P, F)
    cs = cs_profiles(ds, C, PROFILES, full=False)
    return a, res, {"ds": ds, "pieces": P, "zones": zones(ds, P), "flank": F, "contacts": C, "profiles": cs}


def test_each_stage_returns_a_frozen_record(staged):
    _, _, s = staged
    for key, kind in (("pieces", PieceTable), ("zones", ZoneTable), ("flank", FlankPoints),
                      ("contacts", ContactTable), ("profiles", Profiles)):
        rec = s[key]
        assert isinstance(rec, kind)
        name = dataclasses.fields(rec)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(rec, name, getattr(rec, name))


def test_the_pipeline_is_its_stages_in_order(staged):
    """The stages called by hand give the pipeline's numbers and record, bit for bit."""
    _, res, s = staged
    rec = res.record
    P = s["pieces"]
    for f in dataclasses.fields(P):
        np.testing.assert_array_equal(getattr(P, f.name), getattr(rec.pieces, f.name))
    for f in dataclasses.fields(ContactTable):
        np.testing.assert_array_equal(getattr(s["profiles"].points, f.name), getattr(rec.points, f.name))
    np.testing.assert_array_equal(s["flank"].extra_piece, rec.extra_piece)
    assert s["zones"].zones == rec.zones
    for key, v in s["zones"].metrics.items():
        np.testing.assert_array_equal(v, res.metrics[key])
    for prof in PROFILES:
        values, r = profile_backlash(s["ds"], prof, s["profiles"].tables(prof), s["profiles"].basin, 0.0)
        assert isinstance(r, ProfileBacklash)
        for key, v in values.items():
            np.testing.assert_array_equal(v, res.metrics[key])
        np.testing.assert_array_equal(r.gap, rec.backlash[prof].gap)


def test_the_result_is_one_keyed_metrics_result(staged):
    a, res, _ = staged
    assert isinstance(res, BatchResult) and isinstance(res.record, Record)
    assert all(isinstance(k, tuple) and len(k) == 2 for k in res.metrics)      # (metric, profile or None)
    assert res.invalid == {} and res.errors == {"fitted": {}, "given": {}} and res.nd == 1
    assert res.parts is None and res.curves is None                           # not asked for
    m = a.metrics()
    assert res.metrics[("backlash_mean_um", "fitted")][0] == m["fitted"]["backlash_mean_um"]
    assert res.metrics[("conjugate_length_mm", None)][0] == m["conjugate_length_mm"]


def test_the_record_holds_each_profiles_gap_source(staged):
    _, res, _ = staged
    assert isinstance(res.record.backlash["fitted"].source, ExactGap)
    assert isinstance(res.record.backlash["conjugate"].source, SampledGap)
    assert set(res.record.backlash["fitted"].active) == {"u", "kind"}


def test_flank_points_are_ascending_with_their_sources(staged):
    _, _, s = staged
    F = s["flank"]
    assert F.u.shape == F.src.shape
    finite = np.isfinite(F.u)
    assert np.all(np.diff(np.where(finite, F.u, np.inf), axis=1)[finite[:, 1:]] > 0)   # rows ascending
    assert np.all(F.src[~finite] == -1) and np.all(F.src[finite] >= 0)


def test_the_record_maps_piece_ends_to_their_pieces(staged):
    _, res, _ = staged
    ep, P = res.record.extra_piece, res.record.pieces
    assert ep.shape == (1, 2 + 2 * np.bincount(P.gid).max())
    assert np.all(ep[:, :2] == -1)
    used = ep >= 0
    assert np.all(P.gid[ep[used]] == np.nonzero(used)[0])            # each its own design's piece
    assert np.array_equal(np.sort(ep[:, 2::2][ep[:, 2::2] >= 0]), np.arange(len(P.gid)))
    np.testing.assert_array_equal(ep[:, 2::2], ep[:, 3::2])          # a piece's lo and hi columns


def test_pieces_by_design_partitions_the_pieces(staged):
    _, res, _ = staged
    P = res.record.pieces
    parts = P.by_design(1)
    assert len(parts) == 1 and np.array_equal(np.sort(parts[0]), np.arange(len(P.gid)))
