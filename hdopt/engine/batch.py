"""The engine: the analysis of `analysis.analyse` run for many designs at once (what `Objectives.evaluate`
and `.jacobian`, `hdopt tolerance` and the report run), one stage a module.

    errors = drive(numerics, designs, chunk, rule, prepare, put)    # prepare(BatchResult), put(i, j, prepared)
    res = Batch(shared, teeth, designs, profiles=("fitted",)).run()  # BatchResult: res.metrics[(name, profile)]

The pipeline (`Batch.run`) is a sequence of stages, each a function of the batch's designs (`grid.Designs`:
what they share, their tooth fields and the per-element gathers) and the records of the stages before,
returning a frozen record of its own:

    pieces = conjugate.contact_pieces(ds)              # the monotone contact pieces (PieceTable)
    zones = conjugate.zones(ds, pieces)                # the zone metrics (ZoneTable)
    F = contacts.flank_points(ds, pieces)              # the flank points reported (FlankPoints)
    C = contacts.contacts(ds, pieces, F)               # every contact of every point (ContactTable)
    cs = profiles.cs_profiles(ds, C, profiles, full)   # conjugate, fitted, given CS (Profiles)
    backlash.profile_backlash(ds, prof, cs.tables(prof), cs.basin, tau)   # per profile (ProfileBacklash)
    parts.parts(...)                                   # full: each design's parts of an Analysis

Every stage works on flat arrays over (design, ...) with a design id per element, and every root or
minimum of all designs is one vectorised call (`roots.bracketed_roots`, `roots.bounded_minima`), whose
iterations are elementwise, so each design's numbers are those of its own `analyse` (the same brackets,
the same formula functions of the model, the same circle fit). The gap against each CS profile comes
from a source of `gaps` (`ExactGap` for the double-arc CS, `SampledGap` for the conjugate one) behind one
interface. The only designs without a result are invalid ones, with their rule: no tooth, no wave
generator, no conjugate profile (and no fitted CS, where the caller needs it).
"""
from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np

from ..errors import InvalidDesign
from ..metrics import EXACT_PROFILES, METRIC
from ..model.profile import FlexsplineTooth, flank_rules
from ..model.strength import root_index, root_strengths
from .backlash import ProfileBacklash, design_curves, profile_backlash
from .conjugate import PieceTable, contact_pieces, zones
from .contacts import ContactTable, contacts, flank_points
from .grid import Designs, Shared
from .parts import parts
from .profiles import cs_profiles

CHUNK = 1000               # designs evaluated together (memory: the contact scan is 3 x 361 poses a design)


@dataclasses.dataclass(frozen=True)
class Record:
    """What the derivatives (`derivatives.batch_grad`) need of a batch's run: its designs (`grid.Designs`),
    the CS profiles analysed and the smoothing tau (mm); the contact pieces, each design's `Zones`, the
    primary contacts that make the conjugate CS (points), the flank points' piece ends (extra_piece:
    `contacts.FlankPoints`), the fitted circles (nd, 6; None where no fit ran), the double-arc CS tables
    ({"fitted" | "given": a FlankTable or None per design}) and the backlash of each profile that some
    design has ({profile: ProfileBacklash})."""

    designs: Designs
    profiles: tuple
    tau: float
    pieces: PieceTable
    zones: tuple
    points: ContactTable
    extra_piece: np.ndarray
    circles: np.ndarray | None
    tables: dict
    backlash: dict[str, ProfileBacklash]


@dataclasses.dataclass(frozen=True)
class BatchResult:
    """A batch's results: metrics {(metric, profile or None): (nd,) values in reported units}; invalid
    {design: rule} (no conjugate profile); errors {"fitted" | "given": {design: InvalidDesign}} (no such
    CS); with full, parts (per design the parts of an `analysis.Analysis`, its row of metrics among them;
    None: invalid); with curves,
    curves ({profile: per design its backlash per pair and gap over the path, None without the CS}); with
    record, record (`Record`)."""

    metrics: dict
    invalid: dict
    errors: dict
    parts: list | None = None
    curves: dict | None = None
    record: Record | None = None

    @property
    def nd(self) -> int:
        """The number of designs of the batch."""
        return len(self.metrics[("conjugate_length_mm", None)])


def drive(numerics, designs, chunk: int, rule: list, prepare, put, require_fitted: bool = False,
          **options) -> dict:
    """Run the engine over designs (Design, or None: not finite; any gear set, one number of flexspline
    teeth) in chunks of `chunk` (`Batch(..., **options)`): each design without a result gets its rule
    (rule[i]: the tooth or the wave generator does not exist, no conjugate profile, with require_fitted no
    fitted CS); each chunk's batch runs, prepare(result) works out what the caller needs of its
    `BatchResult`, and put(i, j, prepared) takes design i (the chunk's j-th). Returns the designs of the
    chunks that raised an error the engine does not expect ({i: why}; their rule says so too)."""
    shared, teeth, idx = None, [], []
    for i, d in enumerate(designs):
        if d is None:
            rule[i] = "not_finite"
            continue
        try:
            shared = shared or Shared(numerics, d.z_f)
            shared.wave_index(d)
            teeth.append(FlexsplineTooth.from_design(d, check=False))
            idx.append(i)
        except InvalidDesign as exc:
            rule[i] = exc.rule
    shape = flank_rules(teeth, [designs[i] for i in idx])          # the flanks' shapes, all at once
    for i, err in zip(idx, shape):
        if err is not None:
            rule[i] = err.rule
    teeth = [t for t, err in zip(teeth, shape) if err is None]
    idx = [i for i, err in zip(idx, shape) if err is None]
    asked = (*options.get("profiles", ("fitted",)), *(("fitted",) if options.get("fit") else ()))
    needed = [p for p in EXACT_PROFILES if p in asked] if require_fitted else []
    errors: dict[int, str] = {}
    for s in range(0, len(idx), chunk):
        ids = idx[s:s + chunk]
        try:
            res = Batch(shared, teeth[s:s + chunk], [designs[i] for i in ids], **options).run()
            prepared = prepare(res)
        except Exception as exc:  # noqa: BLE001 - an error the engine does not expect: those designs fail
            why = f"engine_error: {type(exc).__name__}: {exc}"
            for i in ids:
                errors[i] = rule[i] = why
            continue
        for j, i in enumerate(ids):
            why = res.invalid.get(j)
            for prof in needed:
                if why is None and j in res.errors[prof]:
                    why = res.errors[prof][j].rule
            if why is not None:
                rule[i] = why
                continue
            put(i, j, prepared)
    return errors


class Batch:
    """The analysis of many designs (teeth) that share `shared`: profiles, the CS profiles whose backlash
    it computes; full, also the deviations of the fitted CS, the double contact and each design's parts
    of an `analysis.Analysis`; smoothing (mm), the smooth backlash maximum and margin instead of the exact
    ones; record, what the derivatives need (`Record`); curves, each design's backlash per pair and gap
    over the path (for the report's figures); fit, the fitted CS (its circles in the record) where the
    backlash against it is not asked for; own_cs, each design's own fitted circles as its given CS (the
    face's fixed CS at its design section, MODEL.md §12)."""

    def __init__(self, shared: Shared, teeth: list[FlexsplineTooth], designs, record: bool = False,
                 profiles=("fitted",), full: bool = False, smoothing: float = 0.0, curves: bool = False,
                 fit: bool = False, own_cs: bool = False):
        self.designs = Designs(shared, teeth, designs)
        self.record, self.profiles, self.full, self.fit, self.own_cs = record, tuple(profiles), full, fit, own_cs
        self.tau, self.with_curves = float(smoothing), curves

    def run(self) -> BatchResult:
        """The stages in order, and the batch's `BatchResult`."""
        ds = self.designs
        pieces = contact_pieces(ds)
        zone = zones(ds, pieces)
        F = flank_points(ds, pieces)
        C = contacts(ds, pieces, F)
        cs = cs_profiles(ds, C, self.profiles, self.full, self.fit, self.own_cs)
        metrics = dict(zone.metrics)
        results = {}
        for prof in self.profiles:
            values, results[prof] = profile_backlash(ds, prof, cs.tables(prof), cs.basin, self.tau)
            metrics.update(values)
        metrics.update(self.profile_metrics(cs))
        out = {}
        if self.with_curves:
            out["curves"] = {prof: design_curves(ds, r) for prof, r in results.items()}
        if self.full:
            each = parts(ds, pieces, zone, C, cs, results,
                         root_strengths(SimpleNamespace(**ds.T), np.array([d.m for d in ds.designs])))
            metrics[("double_contact_length_mm", None)] = np.array(
                [p["double_contact_length"] if p is not None else np.nan for p in each])
            # each Analysis reads its numbers from the batch's metrics: its row of them
            out["parts"] = [None if p is None else {**p, "values": {k: float(v[d]) for k, v in metrics.items()}}
                            for d, p in enumerate(each)]
        if self.record:
            out["record"] = Record(ds, self.profiles, self.tau, pieces, zone.zones, cs.points, F.extra_piece,
                                   cs.circles, {prof: cs.tables(prof) for prof in EXACT_PROFILES},
                                   {prof: r for prof, r in results.items() if r is not None})
        return BatchResult(metrics, cs.invalid, cs.errors, **out)

    def profile_metrics(self, cs) -> dict:
        """The metrics of the CS profiles themselves and of the root: the conjugate CS's undercut, the root
        stress index, the fitted CS's radii and, with full, its largest deviation."""
        ds = self.designs
        out = {("cs_undercut", None): np.array([float(c.undercut) if c is not None else np.nan for c in cs.conjugate]),
               ("root_stress_index", None): root_index(SimpleNamespace(**ds.T), np.array([d.m for d in ds.designs]))}
        for k, arc in enumerate(("concave", "convex")):
            out[(f"fitted_cs_{arc}_radius", None)] = np.array(
                [(f.concave_radius, f.convex_radius)[k] if f is not None else np.nan for f in cs.fitted])
        if self.full:
            out[("fitted_cs_max_dev_um", None)] = np.array(
                [f.max_dev * METRIC["fitted_cs_max_dev_um"].scale if f is not None else np.nan for f in cs.fitted])
        return out
