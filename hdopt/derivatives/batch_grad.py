"""Exact first derivatives of every differentiable metric, for many designs at once (`Objectives.jacobian`).

    grads = BatchGradients(record, model).metrics()  # {(metric, profile): (values (nd,), d/dp (nd, np))}

Every reported number is, at a given design, an explicit function of a few solved quantities: roots
(contact poses, ends of contact runs, ends of engagement), extrema (turning points of the contact
curves) and optima (the fitted circles). A batch run with record=True (`engine.batch.Batch`) returns
every one of them for every design in its `engine.batch.Record`: the ends of the contact pieces (and
what ends each), the primary contacts that make the conjugate CS (and where each flank point comes
from), the fitted circles, the tooth pairs and the local least gaps of each CS profile. Their derivatives follow from the implicit
function theorem at the numeric solution - a minimum or maximum takes the derivative of its active
element, a fit the optimality condition - with the model's partial derivatives from the CasADi graphs of
`symbolic`, evaluated on all elements of all designs at once (`SymbolicModel.call`, one mapped call per
graph and segment). The values come out of the same graphs (the tests' CasADi oracle compares them with
the engine's).

This module assembles them stage by stage, as the engine computes them: `graphs` (the graphs at elements
of the designs), `zones` (the contact pieces' ends and the zone metrics), `profiles` (the conjugate CS's
points, the fitted circles, theta_CS), `gaps` (the exact and the sampled gap: two sources, one interface)
and `backlash` (the pairs' statistics, the margin, the least gap). It is the one place that reads the
batch's record, and gives each stage the records of the engine's stage it mirrors.

p is the model's parameters (`SymbolicModel.fields`): the tooth's rho_a, rho_f, gamma, and any other field
of the gear set; as those move, so do the wave generator (the poses at a fixed phi1, the tooth pairs'
phi1 at their fixed phi), r_c and the CS band.
"""
from __future__ import annotations

import numpy as np

from ..engine.batch import Record
from ..metrics import EXACT_PROFILES, METRIC, SUMMARY_METRICS
from .backlash import BacklashGrads
from .gaps import ExactGapGrad, SampledGapGrad
from .graphs import Graphs
from .profiles import ProfileGrads
from .zones import ZoneGrads


class BatchGradients:
    """The derivatives of one recorded batch (the `Record` of `Batch(..., record=True).run()`); fixed_cs: with
    the generated CS profiles held where they are (as a given CS: only the flank offset moves the fitted
    one), the sensitivities of MODEL.md §11. Its stages: graphs (`Graphs`), zones (`ZoneGrads`), profiles (`ProfileGrads`), and each profile's backlash
    record and table (`backlash_rec`, `tables`)."""

    def __init__(self, rec: Record, model, fixed_cs: bool = False):
        self.rec, self.fixed_cs = rec, fixed_cs
        self.graphs = Graphs(rec.designs, model)
        self.zones = ZoneGrads(self.graphs, rec.pieces, rec.zones)
        self.profiles = ProfileGrads(self.graphs, rec.points, rec.extra_piece, rec.pieces, rec.circles, fixed_cs)
        self.backlash_rec = rec.backlash
        self.tables = rec.tables

    def gap_grad(self, prof, pts, given_motion=None):
        """The gap's derivative against CS profile prof (`gaps.ExactGapGrad`, `gaps.SampledGapGrad`), from the
        conjugate CS points pts (`ProfileGrads.cs_points`; None where not needed), a given CS moving by
        given_motion (see `metrics`); None where no design has the profile."""
        r = self.backlash_rec.get(prof)
        if r is None:
            return None
        pr = self.profiles
        if prof not in EXACT_PROFILES:
            return SampledGapGrad(self.graphs, r.source, pr.conjugate_tables(pts))
        # the fitted CS moves with its fit unless held; a given one is held unless it moves by given_motion
        if prof == "fitted" and not self.fixed_cs:
            dc = pr.circle_grads(pts)
        elif prof == "given" and given_motion is not None:
            dc = np.asarray(given_motion, dtype=float)
        else:
            dc = np.zeros((self.graphs.nd, 6, self.graphs.n))
        return ExactGapGrad(self.graphs, r.source, self.tables[prof], pr.offset_motion(dc))

    def circle_motion(self) -> np.ndarray:
        """d/dp (nd, 6, n) of each design's fitted CS circles (K1x, K1y, R1, K2x, K2y, R2, before the flank
        offset): the implicit function theorem on each fit's optimum (`ProfileGrads.circle_grads`)."""
        return self.profiles.circle_grads(self.profiles.cs_points(self.zones.piece_ends()[1]))

    def metrics(self, keys=None, given_motion=None) -> dict:
        """{(name, profile or None): (values from the graphs (nd,), d/dp (nd, n))} of every differentiable
        metric, in the metrics' units (mm, deg; um for the backlash metrics); keys: only those (name,
        profile) pairs (and what they need: no zones without a zone metric, no conjugate CS points where the
        CS is held and double-arc); given_motion (nd, 6, n): d/dp of each design's given CS circles (K1x,
        K1y, R1, K2x, K2y, R2, before the flank offset; None: held), a CS that moves with another analysis
        (a face section meshing with its design section's fitted CS, MODEL.md §12)."""
        want = None if keys is None else set(keys)
        zones = want is None or any(prof is None and name != "root_stress_index" for name, prof in want)
        profiles = [p for p in self.rec.profiles if want is None or any(q == p for _, q in want)]
        points = "conjugate" in profiles or ("fitted" in profiles and not self.fixed_cs)
        out = {}
        if zones or points:
            u, du, dphi1 = self.zones.piece_ends()
        if zones:
            for k, (v, g) in self.zones.metrics(u, du, dphi1).items():
                s = METRIC[k].scale
                out[(k, None)] = (v * s, g * s)
        if want is None or ("root_stress_index", None) in want:
            out[("root_stress_index", None)] = self.graphs.root()
        pts = self.profiles.cs_points(du) if points else None
        for prof in profiles:
            gap = self.gap_grad(prof, pts, given_motion)
            bl = BacklashGrads(self.graphs, gap, self.backlash_rec.get(prof) if gap is not None else None, self.rec.tau)
            for short, (v, g) in bl.metrics().items():
                name = SUMMARY_METRICS[short]
                s = METRIC[name].scale
                out[(name, prof)] = (v * s, g * s)
        return out
