"""One full analysis of a design: contacts, zones, CS profiles and backlash (MODEL.md §3-§7).

`analyse` runs the engine (`batch`) on a batch of one; `Analysis` holds one design's results, and
`Analysis.metrics` is the single place where its numbers become the reported units (µm for backlash and
deviations, degrees for poses).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidDesign
from ..metrics import PROFILES, UM_PER_MM
from ..model.contact import Contacts
from ..model.design import Design, Numerics
from ..model.profile import SEGMENTS, FlexsplineTooth
from ..model.spline import ConjugateCS, FittedCS
from ..model.strength import RootStrength
from ..model.wave import NeutralCurve
from .backlash import BacklashResult
from .batch import Batch
from .grid import Shared
from .conjugate import Piece, Zones

CS_PROFILES = PROFILES          # conjugate, fitted, given (MODEL.md §6, §10)
# a CS profile's metrics in summary.json, in their order there
PROFILE_METRICS = ("backlash_max_um", "backlash_mean_um", "backlash_std_um", "interference_margin_um",
                   "interference_at_phi_deg", "least_gap_um", "least_gap_at_phi_deg", "engaged_pairs", "backlash_cv",
                   "backlash_working_mean_um", "backlash_working_max_um")


@dataclass(frozen=True)
class Analysis:
    design: Design
    numerics: Numerics
    tooth: FlexsplineTooth
    wave: NeutralCurve
    pieces: tuple[Piece, ...]
    contacts: Contacts
    zones: Zones
    double_contact_length: float
    secondary_distance: np.ndarray      # per secondary contact (branch 2), mm to the conjugate CS
    conjugate_cs: ConjugateCS
    fitted_cs: FittedCS | None
    fitted_error: InvalidDesign | None
    backlash: dict[str, BacklashResult | None]
    given_cs: FittedCS | None = None          # the given CS (circular.profile: given), offset
    given_error: InvalidDesign | None = None
    root: RootStrength | None = None          # the tooth root strength index and its parts (MODEL.md §7a)
    values: dict | None = None                # the engine's metrics of this design {(metric, profile): value}

    def metrics(self) -> dict:
        """The metrics of OUTPUTS.md (summary.json's `metrics`), in reported units: the engine's (`values`),
        with the root strength's parts and each CS profile's basin and walls."""
        v = self.values
        out = {key: v[(key, None)] for key in ("conjugate_length_mm",)}
        out["conjugate_length_by_segment_mm"] = {s: v[(f"conjugate_length_{s}_mm", None)] for s in SEGMENTS}
        out.update({key: v[(key, None)] for key in ("secondary_length_mm", "double_contact_length_mm", "blank_zone_deg",
                                                    "contact_poses_deg", "teeth_in_contact")})
        out.update(cs_undercut=bool(v[("cs_undercut", None)]), root_stress_index=v[("root_stress_index", None)],
                   root_stress=self.root.summary())
        for name in self.profiles():
            b = self.backlash.get(name)
            if b is None:
                out[name] = None
                continue
            out[name] = {k: v[(k, name)] for k in PROFILE_METRICS}
            out[name]["engaged_pairs"] = int(out[name]["engaged_pairs"])
            out[name].update(contact_basin_deg=[math.degrees(v) for v in b.basin],
                             walls_deg=[_deg_or_none(v) for v in b.walls])
        return out

    def fitted_summary(self) -> dict | None:
        return cs_summary(self.fitted_cs)

    def given_summary(self) -> dict | None:
        """The given CS as meshed (offset), and its signed distances from this flexspline's conjugate CS."""
        return cs_summary(self.given_cs)

    def profiles(self) -> tuple[str, ...]:
        """The CS profiles this design is reported against: conjugate, fitted, and given where it has one."""
        return tuple(p for p in CS_PROFILES if p != "given" or self.design.given_cs is not None)

    def derived(self) -> dict:
        d, w = self.design, self.wave
        return {"r_f": d.r_f, "r_c": d.r_c, "r_m": d.r_m, "w0": d.w0, **w.axes(),
                "gamma_deg": math.degrees(self.tooth.gamma)}


def cs_summary(f: FittedCS | None) -> dict | None:
    """A double-arc CS flank (fitted or given) as summary.json gives it: circles, tangent points, the
    conjugate points' distances from it (signed: + into the CS material)."""
    if f is None:
        return None
    return {
        "concave": {"radius": f.concave_radius, "centre": list(f.concave_centre)},
        "convex": {"radius": f.convex_radius, "centre": list(f.convex_centre)},
        "max_dev_um": f.max_dev * UM_PER_MM,
        "rms_dev_um": f.rms_dev * UM_PER_MM,
        "max_dev_signed_um": [v * UM_PER_MM for v in f.max_dev_signed],
        "tangent_points": [list(p) for p in f.tangent_points],
        "n_fit_points": list(f.n_fit),
    }


def _deg_or_none(v: float) -> float | None:
    return math.degrees(v) if math.isfinite(v) else None


def analyse(design: Design, numerics: Numerics = Numerics(), profiles=None) -> Analysis:
    """The full analysis of one design: the engine (`batch.Batch`) run on a batch of one; raises
    InvalidDesign where the flexspline tooth, the wave generator or the conjugate profile does not exist.

    `profiles`: the CS profiles whose backlash is computed (the others are None in `backlash`; default:
    conjugate, fitted, and given where the design has a given CS); the objectives ask only for the one
    they use."""
    if profiles is None:
        profiles = ("conjugate", "fitted", *(("given",) if design.given_cs is not None else ()))
    tooth = FlexsplineTooth.from_design(design)
    shared = Shared(numerics, design.z_f)
    wave = shared.waves[shared.wave_index(design)]
    res = Batch(shared, [tooth], [design], profiles=tuple(p for p in CS_PROFILES if p in profiles), full=True).run()
    if 0 in res.invalid:
        raise InvalidDesign("no_conjugate_profile", "the flank has no primary contact inside the band")
    return Analysis(design, numerics, wave=wave, **res.parts[0])
