"""The parts of each design's `analysis.Analysis`, from the records of a batch's stages (the engine's full
mode): its contact pieces, contacts, zones, double contact, CS profiles, backlash per profile and root
strength, per design.

    out = parts(ds, pieces, zones, contacts, profiles, backlash, roots)    # a dict or None per design
"""
from __future__ import annotations

import numpy as np

from ..metrics import PROFILES
from .backlash import backlash_result, candidates_by_row, least_gap_phi1
from .conjugate import KIND_NAMES, Piece, PieceTable, ZoneTable
from .contacts import ContactTable, design_contacts, double_contacts
from .profiles import Profiles


def parts(ds, P: PieceTable, zones: ZoneTable, C: ContactTable, cs: Profiles, results: dict, roots) -> list:
    """Per design of ds (`grid.Designs`): the parts of `analysis.Analysis` (None for an invalid design), from
    the pieces, zones, contacts and CS profiles of the batch, its backlash per profile ({profile:
    `backlash.ProfileBacklash` or None}) and the root strengths (one a design)."""
    out = [None] * ds.nd
    ranges = P.by_design(ds.nd)
    rows = {prof: {int(d): i for i, d in enumerate(r.dd)} if r is not None else {} for prof, r in results.items()}
    # the poses each design's backlash reports in phi, and its candidates, of every profile at once
    ng = len(ds.sh.gap_grid)
    per = {prof: (ds.phi(least_gap_phi1(r.lg), r.dd[:, None]),
                  ds.phi(np.broadcast_to(ds.sh.gap_grid, (len(r.dd), ng)), r.dd[:, None]),
                  candidates_by_row(r.lg, len(r.dd))) for prof, r in results.items() if r is not None}
    dc_length, dc_dist, dc_gid = double_contacts(C, cs.conjugate, ds.sh.numerics.contact_tolerance)
    for d in range(ds.nd):
        if cs.conjugate[d] is None:
            continue
        lo, hi = np.searchsorted(dc_gid, [d, d + 1])
        backlash = {}
        for prof in PROFILES:
            i = rows.get(prof, {}).get(d)
            r = results.get(prof)
            if i is None:
                backlash[prof] = None
                continue
            phis, curve_phi, own = per[prof]
            backlash[prof] = backlash_result(ds.sh.phi_j, r.g_r[i], r.g_l[i], r.stats[i], r.lg, i, own[i], phis[i],
                                             curve_phi[i], r.curve[i])
        out[d] = {"tooth": ds.teeth[d], "pieces": design_pieces(P, ranges[d]), "contacts": design_contacts(ds, C, d),
                  "zones": zones.zones[d], "double_contact_length": float(dc_length[d]),
                  "secondary_distance": dc_dist[lo:hi], "conjugate_cs": cs.conjugate[d], "fitted_cs": cs.fitted[d],
                  "fitted_error": cs.errors["fitted"].get(d), "given_cs": cs.given[d],
                  "given_error": cs.errors["given"].get(d), "backlash": backlash, "root": roots[d]}
    return out


def design_pieces(P: PieceTable, which) -> tuple[Piece, ...]:
    """The pieces which (indices of P) as `Piece`s: each its knots' poses and u, and what ends it."""
    KPH, KU, KK = P.knot_phi1, P.knot_u, P.knot_kind
    return tuple(Piece(int(P.seg[p]), KPH[P.start[p]:P.end[p] + 1].copy(), KU[P.start[p]:P.end[p] + 1].copy(),
                       (KIND_NAMES[KK[P.start[p]]], KIND_NAMES[KK[P.end[p]]]), int(P.curve[p])) for p in which)
