"""The analysis of `analysis.analyse` run for many designs at once (what `Objectives.evaluate` and
`.jacobian` run by default).

    fallback = drive(base, numerics, designs, chunk, rule, prepare, put)

Only rho_a, rho_f and gamma vary within a batch, so the wave generator and the kinematics of every fixed
pose grid (the contact scan's poses, the tooth pairs' poses and the gap grid) are computed once. Every
stage works on flat arrays over (design, ...) with a design id per element, and every root or minimum of
all designs is one vectorised call (`roots.bracketed_roots`, `roots.bounded_minima`), whose iterations are
elementwise, so each design's numbers are those of its own `analyse` (the same brackets, the same
formula functions of the model, the same circle fit `numerics.circles.fit_circles`).

It computes every metric of summary.json for every design, against the CS profiles asked for: the
zones, the conjugate CS (its undercut removed) and the fitted one, backlash per pair, the least gap and
the margin; with full, also the fit's deviations, the double contact and each design's parts of an
`analysis.Analysis` (`analysis.analyse` is this engine on a batch of one). The gap against each CS
profile comes from a source of `gaps` (`ExactGap` for the double-arc CS, `SampledGap` for the conjugate
one), which `Batch.backlash` builds and uses through one interface. The only designs without a
result are invalid ones, with their rule: no tooth, no wave generator, no conjugate profile (and no
fitted CS, where the caller needs it).
"""
from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np

from ..errors import InvalidDesign
from ..metrics import EXACT_PROFILES, METRIC, PROFILES, SUMMARY_METRICS
from ..model.contact import (
    END_KINDS,
    HALF_PI,
    Contacts,
    centre_velocity,
    hidden_intervals,
    segment_contact,
)
from ..model.gap import TOOTH_CONSTANTS, tooth_constants
from ..model.profile import SEGMENT_FIELDS, FlexsplineTooth, by_segment, flank_rules, segment_point
from ..model.strength import root_index, root_strengths
from ..model.spline import (
    check_fit_points,
    conjugate_profiles,
    fitted_flanks,
    given_flanks,
    many_with_deviations,
    profile_distances,
)
from ..model.wave import Kinematics, build_wave, to_s2
from ..numerics.circles import fit_circles
from ..numerics.intervals import measure_covered, union_intervals
from ..numerics.roots import CONTACT_XTOL, bounded_minima, bracketed_roots
from ..numerics.sorting import group_searchsorted, lexsort_small_groups, merged_order
from .backlash import (
    backlash_result,
    candidates_by_row,
    least_gap_phi1,
    least_gaps,
    smooth_margin_elements,
    soft_extremes,
)
from .conjugate import Piece, Zones, teeth_in_contact
from .gaps import ExactGap, SampledGap, take

ZONE_KEYS = {"conjugate_length_mm": None, "conjugate_length_convex_mm": 0, "conjugate_length_tangent_mm": 1,
             "conjugate_length_concave_mm": 2, "secondary_length_mm": "sec"}
FITTED_KEYS = {name: short for short, name in SUMMARY_METRICS.items()}
TOOTH_FIELDS = ("rho_a", "rho_f", "gamma", "psi_a", "psi_d", "l1", "l2", "l3")
CHUNK = 1000               # designs evaluated together (memory: the contact scan is 3 x 361 poses a design)

KNOT_TURN = 5              # knot kinds: 0 a grid pose (a run's end: the pose range's), 1-4 END_KINDS + 1, 5 a turn
KIND_NAMES = ("range", *END_KINDS, "turn")   # the knot kinds as `conjugate.Piece.kinds` names them


@dataclasses.dataclass(frozen=True, slots=True)
class FlankPoints:
    """The flank points of every design at which contacts are reported (`Batch.flank_points`).

    u: (nd, L) the points, each row ascending, padded with inf beyond its end; src: (nd, L) where each
    comes from, a column of the row [grid (n_flank), l1, l2, piece ends] (-1 in the padding); extra_piece:
    (nd, 2 + 2 * most pieces of a design) the piece whose lo (even columns from 2) or hi (odd) each piece-end
    column is (-1: l1, l2 and unused columns). src and extra_piece are for the derivatives
    (`derivatives.batch_grad`: rec["extra_piece"])."""

    u: np.ndarray
    src: np.ndarray
    extra_piece: np.ndarray


def drive(numerics, designs, chunk: int, rule: list, prepare, put, require_fitted: bool = False,
          **options) -> dict:
    """Run the engine over designs (Design, or None: not finite; any gear set, one number of flexspline
    teeth) in chunks of `chunk` (`Batch(..., **options)`): each design without a result gets its rule
    (rule[i]: the tooth or the wave generator does not exist, no conjugate profile, with require_fitted no
    fitted CS); each chunk's batch runs, prepare(batch, result) works out what the caller needs of it, and
    put(i, j, prepared) takes design i (the chunk's j-th). Returns the designs of the chunks that raised
    an error the engine does not expect ({i: why}; their rule says so too)."""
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
    errors: dict[int, str] = {}
    for s in range(0, len(idx), chunk):
        ids = idx[s:s + chunk]
        try:
            b = Batch(shared, teeth[s:s + chunk], [designs[i] for i in ids], **options)
            res = b.run()
            prepared = prepare(b, res)
        except Exception as exc:  # noqa: BLE001 - an error the engine does not expect: those designs fail
            why = f"engine_error: {type(exc).__name__}: {exc}"
            for i in ids:
                errors[i] = rule[i] = why
            continue
        for j, i in enumerate(ids):
            why = res["invalid"].get(j)
            for prof in EXACT_PROFILES if require_fitted else ():
                if why is None and prof in options.get("profiles", ("fitted",)) and j in res[f"{prof}_error"]:
                    why = res[f"{prof}_error"][j].rule
            if why is not None:
                rule[i] = why
                continue
            put(i, j, prepared)
    return errors


class Shared:
    """What the designs of a batch share: the resolutions, the pose grids, the number of flexspline teeth
    (the tooth pairs); and the distinct wave generators of their designs, each with the kinematics of the
    fixed pose grids and the tooth pairs' poses on it."""

    def __init__(self, nm, z_f: int):
        self.numerics, self.z_f = nm, z_f
        self.grid = np.linspace(-HALF_PI, HALF_PI, nm.n_pose)
        self.gap_grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, nm.n_gap_pose)
        self.phi_j = np.arange(z_f // 4 + 1) * 2.0 * math.pi / z_f
        self.working = self.phi_j <= nm.working_zone * (1.0 + 1e-12)   # the pairs of the working zone (MODEL.md §7)
        self.waves, self.kin_grid, self.phi1_j, self.kin_pairs, self.kin_gap = [], [], [], [], []
        self._index: dict[tuple, int] = {}
        self._stacked: dict[tuple, object] = {}

    def stacked(self, name: str):
        """The per-wave kinematics `name` (kin_grid, kin_pairs, kin_gap) as one Kinematics of (wave, poses)
        arrays, or "pair_phi1": the pairs' phi1 (j, then -j) as (wave, 2 pairs); stacked once for the waves
        there are (a batch of many waves indexes them, chunk after chunk)."""
        if name == "pair_phi1":
            return self.over_waves(name, lambda: np.array([np.r_[p, -p] for p in self.phi1_j]))
        kins = getattr(self, name)
        return self.over_waves(name, lambda: Kinematics(*(None if kins[0][f] is None else np.stack([k[f] for k in kins])
                                                          for f in range(len(Kinematics._fields)))))

    def over_waves(self, name: str, build):
        """build(): an array over the wave generators there are, made once for as many as there are (a
        batch of many waves adds them chunk after chunk)."""
        key = (name, len(self.waves))
        if key not in self._stacked:
            self._stacked[key] = build()
        return self._stacked[key]

    def wave_parameters(self) -> dict[str, np.ndarray]:
        """Each parameter of the wave generators as an array over them (their dataclass fields)."""
        return self.over_waves("parameters", lambda: {f.name: np.array([getattr(v, f.name) for v in self.waves])
                                                      for f in dataclasses.fields(self.waves[0])})

    def phi_terms(self) -> np.ndarray:
        """The waves' `phi_terms` as one array (wave, K + 1): the shorter series end in zeros."""
        def build():
            terms = [w.phi_terms for w in self.waves]
            out = np.zeros((len(terms), max(len(t) for t in terms)))
            for i, t in enumerate(terms):
                out[i, :len(t)] = t
            return out
        return self.over_waves("phi_terms", build)

    def wave_index(self, d) -> int:
        """The index of design d's wave generator among the batch's (built on first use; InvalidDesign
        where it does not exist). Its kinematics on the fixed pose grids follow in `complete`."""
        if d.z_f != self.z_f:
            raise ValueError(f"a batch has one number of flexspline teeth ({self.z_f}), not {d.z_f}")
        key = (d.r_m, d.w0, d.z_f, d.z_c, d.wave_generator, d.kinematics)
        if key not in self._index:
            self.waves.append(build_wave(d))
            self._index[key] = len(self.waves) - 1
        return self._index[key]

    def complete(self) -> None:
        """The kinematics of the fixed pose grids (the scan's, the pairs', the gap's) and the pairs' phi1 of
        the waves that have none yet: the waves of one kind together, as one wave whose parameters are
        arrays over them (a column each), so that many distinct wave generators cost a few vectorised
        calls; each wave's rows are its own numbers."""
        k = len(self.kin_grid)
        while k < len(self.waves):
            kind = type(self.waves[k])
            n = next((i for i in range(k, len(self.waves)) if type(self.waves[i]) is not kind), len(self.waves)) - k
            new = self.waves[k:k + n]
            wave = new[0] if n == 1 else dataclasses.replace(new[0], **{
                f.name: np.array([getattr(w, f.name) for w in new], dtype=float)[:, None]
                for f in dataclasses.fields(new[0])})
            terms = None if n == 1 else self.phi_terms()[k:k + n, None, :]
            phi1_j = np.broadcast_to(wave.phi1_of_phi(self.phi_j[None, :], terms=terms), (n, len(self.phi_j)))
            grids = [np.broadcast_to(self.grid, (n, len(self.grid))), np.c_[phi1_j, -phi1_j],
                     np.broadcast_to(self.gap_grid, (n, len(self.gap_grid)))]
            for store, x in zip((self.kin_grid, self.kin_pairs, self.kin_gap), grids):
                kin = wave.kinematics(x, phi_terms=terms)
                store.extend(Kinematics(*(None if f is None else np.broadcast_to(f, x.shape)[i] for f in kin))
                             for i in range(n))
            self.phi1_j.extend(phi1_j[i] for i in range(n))
            k += n


class Batch:
    """The analysis of many designs (teeth) that share `shared`: profiles, the CS profiles whose backlash
    it computes; full, also the deviations of the fitted CS, the double contact and each design's parts
    of an `analysis.Analysis`; smoothing (mm), the smooth backlash maximum and margin instead of the exact
    ones; record, what the derivatives need (`derivatives.batch_grad`; each profile's gap source among
    them); curves, each design's backlash per
    pair and gap over the path ("curves": for the report's figures)."""

    def __init__(self, shared: Shared, teeth: list[FlexsplineTooth], designs, record: bool = False,
                 profiles=("fitted",), full: bool = False, smoothing: float = 0.0, curves: bool = False):
        self.sh, self.nd, self.teeth, self.designs = shared, len(teeth), teeth, designs
        self.widx = np.array([shared.wave_index(d) for d in designs], dtype=int)
        shared.complete()
        self.one_wave = len(set(self.widx.tolist())) <= 1
        self.wave = shared.waves[self.widx[0]] if self.nd else None
        self.r_c = np.array([d.r_c for d in designs])
        self.band_lo = np.array([d.band[0] for d in designs])
        self.band_hi = np.array([d.band[1] for d in designs])
        arr = {f: np.array([getattr(t, f) for t in teeth]) for f in TOOTH_FIELDS}
        for f in ("O_a", "O_f", "B"):
            arr[f] = tuple(np.array([getattr(t, f)[i] for t in teeth]) for i in (0, 1))
        arr.update(tooth_constants(SimpleNamespace(**arr)))      # for the exact gap, once a design
        self.T = arr
        self._tooth_rows: dict = {}                        # `tooth_rows`, by tuple of fields
        self.mid = {0: 0.5 * (arr["gamma"] + arr["psi_a"]), 2: 0.5 * (arr["gamma"] + arr["psi_d"])}
        self.mid_cs = {k: np.stack([v, np.cos(v), np.sin(v)]) for k, v in self.mid.items()}   # for the root finders
        self.bounds = {0: (np.zeros(self.nd), arr["l1"]), 1: (arr["l1"], arr["l2"]), 2: (arr["l2"], arr["l3"])}
        self.invalid: dict[int, str] = {}                  # designs without a result, and why
        self.fitted_error: dict[int, InvalidDesign] = {}   # designs without a fitted CS, and why
        self.given_error: dict[int, InvalidDesign] = {}    # designs without the given CS, and why
        self.record, self.rec = record, {}
        self.profiles, self.full, self.tau, self.with_curves = tuple(profiles), full, float(smoothing), curves

    # -- per-element wave, tooth and formulas ------------------------------------------------------------
    def kin(self, x, gid, pose: bool = True) -> Kinematics:
        """The kinematics at poses x of the designs gid (broadcast together): each its own wave generator."""
        x = np.asarray(x, dtype=float)
        return self.waves_of(gid, x.shape).kinematics(x, pose=pose, phi_terms=self.phi_terms_of(gid, x.shape)
                                                      if pose else None)

    def phi(self, x, gid):
        """phi(phi1) at x of the designs gid (broadcast together)."""
        x = np.asarray(x, dtype=float)
        return self.waves_of(gid, x.shape).phi_of_phi1(x, self.phi_terms_of(gid, x.shape))

    def phi_terms_of(self, gid, shape):
        """The `phi_terms` of the designs gid at elements of `shape` (shape + (K + 1,)); None where the batch
        has one wave (its own)."""
        if self.one_wave:
            return None
        return self.sh.phi_terms()[np.broadcast_to(self.widx[gid], shape)]

    def dphi(self, x, gid):
        """d phi / d phi1 at x of the designs gid (broadcast together)."""
        x = np.asarray(x, dtype=float)
        return self.waves_of(gid, x.shape).dphi_dphi1(x)

    def waves_of(self, gid, shape):
        """The wave generator of the designs gid at elements of `shape`: the batch's one, where it has one;
        else one whose parameters are arrays of `shape`, each element that of design gid's."""
        if self.one_wave:
            return self.wave
        w = np.broadcast_to(self.widx[gid], shape)
        return dataclasses.replace(self.sh.waves[0], **{name: v[w] for name, v in self.sh.wave_parameters().items()})

    def kin_rows(self, name, rows, pose) -> Kinematics:
        """The shared kinematics `name` (kin_pairs, kin_gap: per wave) of designs rows at pose indices pose."""
        if self.one_wave:
            kins = getattr(self.sh, name)
            return take(kins[self.widx[0]] if self.nd else kins[0], pose)
        return take(self.sh.stacked(name), (self.widx[rows], pose))

    def pair_phi1(self, rows, pose):
        """phi1 of the tooth pairs' poses (j, then -j) of designs rows at pair indices pose."""
        return self.sh.stacked("pair_phi1")[self.widx[rows], pose]

    def tooth(self, gid, fields=None):
        """The tooth fields of the designs gid (any shape), as the model's formula functions read them
        (fields: only those): one gather of the fields' rows of the designs' table (`tooth_rows`)."""
        fields = TOOTH_FIELDS + ("O_a", "O_f", "B") + TOOTH_CONSTANTS if fields is None else tuple(fields)
        table, spans = self.tooth_rows(fields)
        G = table[:, gid]
        return SimpleNamespace(**{f: G[a] if n == 0 else (tuple(G[a:a + n]) if point else G[a:a + n])
                                  for f, (a, n, point) in spans.items()})

    def tooth_rows(self, fields):
        """The designs' table of the tooth fields `fields` (a row a number: a point's two, the ends' four)
        and each field's (first row, rows (0: a number), whether a point), made once a batch for each tuple
        of fields."""
        if fields not in self._tooth_rows:
            rows, spans = [], {}
            for f in fields:
                v = self.T[f]
                point = isinstance(v, tuple)
                v = np.stack(v) if point else v
                spans[f] = (len(rows), 0 if v.ndim == 1 else len(v), point)
                rows.extend([v] if v.ndim == 1 else list(v))
            self._tooth_rows[fields] = (np.array(rows, dtype=float).reshape(len(rows), self.nd), spans)
        return self._tooth_rows[fields]

    def contact_u(self, seg, gid, kin, point: bool = True):
        """(u, x1, y1) of segment seg's contact at the poses of kin (`contact.segment_contact`; without point,
        u alone: (u, None, None))."""
        mid = tuple(self.mid_cs[seg][:, gid]) if seg != 1 else None
        with np.errstate(divide="ignore", invalid="ignore"):
            return segment_contact(seg, self.tooth(gid, SEGMENT_FIELDS[seg]), kin, mid, point=point)

    def terms(self, seg, gid, kin, turn: bool = False):
        """u and the four conditions of a contact at the poses of kin (>= 0 each): on the segment (u - lo,
        hi - u) and in the band; with turn, also the angle of the arc's `centre_velocity` (None for the
        line), for the scan."""
        u, x, y = self.contact_u(seg, gid, kin)
        x2, y2 = to_s2(kin, x, y)
        r = np.hypot(x2, y2)
        lo, hi = self.bounds[seg][0][gid], self.bounds[seg][1][gid]
        terms = np.array([u - lo, hi - u, r - self.band_lo[gid], self.band_hi[gid] - r])   # np.stack's
        if not turn:
            return u, terms
        return u, terms, (None if seg == 1 else np.arctan2(*centre_velocity(seg, self.tooth(gid, ("O_a", "O_f")), kin)[::-1]))

    def on_segment(self, seg, gid, u):
        lo_b, hi_b = self.bounds[seg][0][gid], self.bounds[seg][1][gid]
        eps = 1e-12 * self.T["l3"][gid]
        u = np.minimum(np.maximum(u, lo_b), hi_b)                  # np.clip's
        return np.where(u - lo_b < eps, lo_b, np.where(hi_b - u < eps, hi_b, u))

    # -- the pipeline ------------------------------------------------------------------------------------------
    def run(self) -> dict:
        """{(metric, profile or None): (nd,) values in reported units, "invalid": {design: rule} (no
        conjugate profile), "fitted_error": {design: InvalidDesign} (no fitted profile); with full, also
        "parts": per design the parts of an `analysis.Analysis`}."""
        P, KPH, KU, KK = self.pieces()
        out: dict = {"invalid": self.invalid, "fitted_error": self.fitted_error}
        zones = self.zones(P, KPH)
        out.update(zones["metrics"])
        F = self.flank_points(P)
        C = self.contacts(P, KPH, KU, F)
        prim = {k: v[C["branch"] == 1] for k, v in C.items()}
        cs, cs_pts = self.conjugate_profiles(C, prim)
        fitted = self.fit(cs, cs_pts)
        given = self.given(cs) if "given" in self.profiles else [None] * self.nd
        out["given_error"] = self.given_error
        basin = self.basin(prim)
        flanks = {"conjugate": [c.table if c is not None else None for c in cs],
                  "fitted": [f.table if f is not None else None for f in fitted],
                  "given": [f.table if f is not None else None for f in given]}
        results = {}
        for prof in self.profiles:
            metrics, results[prof] = self.backlash(prof, flanks[prof], basin)
            out.update(metrics)
        if self.with_curves:
            out["curves"] = {prof: self.design_curves(r) for prof, r in results.items()}
        out[("cs_undercut", None)] = np.array([float(c.undercut) if c is not None else np.nan for c in cs])
        modules = np.array([d.m for d in self.designs])
        out[("root_stress_index", None)] = root_index(SimpleNamespace(**self.T), modules)
        for k, arc in enumerate(("concave", "convex")):
            out[(f"fitted_cs_{arc}_radius", None)] = np.array(
                [(f.concave_radius, f.convex_radius)[k] if f is not None else np.nan for f in fitted])
        if self.full:
            out[("fitted_cs_max_dev_um", None)] = np.array(
                [f.max_dev * METRIC["fitted_cs_max_dev_um"].scale if f is not None else np.nan for f in fitted])
            out["parts"] = self.parts(P, KPH, KU, KK, zones, C, cs, fitted, given, results,
                                      root_strengths(SimpleNamespace(**self.T), modules))
            out[("double_contact_length_mm", None)] = np.array(
                [p["double_contact_length"] if p is not None else np.nan for p in out["parts"]])
        if self.record:
            self.rec.update(P=P, KPH=KPH, KU=KU, KK=KK, prim=cs_pts, zones=zones["zones"],
                            tables={prof: flanks[prof] for prof in EXACT_PROFILES}, extra_piece=F.extra_piece)
        return out

    def pieces(self):
        """The monotone contact pieces of every segment of every design (`seg_pieces`), one flat table:
        P (per piece: gid, seg, start and end knot, lo and hi u, curve), and the knots' poses, u and kinds."""
        runs = [self.seg_runs(seg) for seg in range(3)]
        live = [r for r in runs if r is not None]
        # the runs' ends inside the pose range refined to roots, all segments together
        gr = np.concatenate([r["gr"] for r in live]) if live else np.zeros(0, dtype=int)
        sr = np.concatenate([np.full(len(r["gr"]), r["seg"]) for r in live]) if live else np.zeros(0, dtype=int)

        def margin(x, idx):
            return by_segment(sr[idx], lambda seg, k: self.terms(seg, gr[idx[k]],
                                                                       self.kin(x[k], gr[idx[k]]))[1].min(axis=0))

        roots = bracketed_roots(margin, np.concatenate([r["a"] for r in live]) if live else np.zeros(0),
                                np.concatenate([r["b"] for r in live]) if live else np.zeros(0), xtol=CONTACT_XTOL,
                                subset=True)
        cuts = np.cumsum([0, *(len(r["gr"]) for r in live)])
        knots = [self.seg_knots(r, roots[c0:c1]) for r, c0, c1 in zip(live, cuts[:-1], cuts[1:])]
        self.move_turns(knots)
        done = {kn["seg"]: self.seg_pieces(kn) for kn in knots}
        none = np.zeros(0, dtype=int)
        empty = {"gid": none, "seg": none, "start": none, "end": none, "ph": np.zeros(0), "u": np.zeros(0),
                 "kind": none, "run": none}
        pieces = [done.get(seg, empty) for seg in range(3)]
        P = {k: np.concatenate([p[k] for p in pieces]) for k in ("gid", "seg", "start", "end", "run")}
        offs = np.cumsum([0] + [len(p["ph"]) for p in pieces])
        counts = [len(p["gid"]) for p in pieces]
        P["start"] = P["start"] + np.repeat(offs[:-1], counts)
        P["end"] = P["end"] + np.repeat(offs[:-1], counts)
        runs = np.cumsum([0] + [int(p["run"].max()) + 1 if len(p["run"]) else 0 for p in pieces])
        P["run"] = P["run"] + np.repeat(runs[:-1], counts)
        KPH = np.concatenate([p["ph"] for p in pieces])
        KU = np.concatenate([p["u"] for p in pieces])
        KK = np.concatenate([p["kind"] for p in pieces])
        P["lo"] = np.minimum(KU[P["start"]], KU[P["end"]])
        P["hi"] = np.maximum(KU[P["start"]], KU[P["end"]])
        P["curve"] = self.curves(P, KPH, KU)
        return P, KPH, KU, KK

    @staticmethod
    def curves(P, KPH, KU):
        """The contact curve of each piece: the pieces of one run, joined with the runs of a neighbouring
        segment that meet them at a junction (the same u, poses within 1e-9 rad), labelled by connected
        components."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        n_run = int(P["run"].max()) + 1 if len(P["run"]) else 0
        if n_run == 0:
            return np.zeros(0, dtype=int)
        # the ends of every piece: (design, segment, u, pose, run)
        k = np.r_[P["start"], P["end"]]
        g, s, r = np.tile(P["gid"], 2), np.tile(P["seg"], 2), np.tile(P["run"], 2)
        u, f = KU[k], KPH[k]
        order = np.lexsort((u, g))
        g, s, r, u, f = g[order], s[order], r[order], u[order], f[order]
        a, b = [], []
        for lag in range(1, 7):                  # ends of one design at one u: a handful at most
            i = np.arange(len(g) - lag)
            j = i + lag
            m = (g[i] == g[j]) & (u[i] == u[j]) & (np.abs(s[i] - s[j]) == 1) & (np.abs(f[i] - f[j]) < 1e-9)
            a.append(r[i[m]])
            b.append(r[j[m]])
        a, b = np.concatenate(a), np.concatenate(b)
        adj = coo_matrix((np.ones(len(a)), (a, b)), shape=(n_run, n_run))
        _, label = connected_components(adj, directed=False)
        return label[P["run"]]

    def seg_runs(self, seg, levels: int = 5, split: int = 24, max_intervals: int = 64):
        """The runs of segment seg's contact of all designs on the pose grid (the first stage of `pieces`):
        the scanned poses (G, ph, U) in (design, pose) order, each run's first and last, and the brackets
        (a, b, design gr) of the run ends inside the pose range, which `pieces` refines to roots; None
        where no design has a contact on the segment.

        The contact's runs on the pose grid, the grid subdivided (`levels` times, `split` parts, at most
        `max_intervals` intervals a design, the nearest to a contact first) wherever the contact crosses an
        end of the segment between two poses that are both outside: a whole run of contacts can be shorter
        than a grid step (near the major axis the contact may sweep a whole arc within a few hundredths of
        a degree, and the arc's root may wrap beyond it within the same step, or turn back where the arc's
        centre velocity turns fast). `pieces` refines each run's ends inside the pose range to roots (their
        kind: the condition that is zero there) and splits the runs at the turning points of u(phi1), each
        moved to the exact extremum (`seg_knots`, `move_turns`, `seg_pieces`)."""
        nd, sh = self.nd, self.sh
        npose = len(sh.grid)
        g2 = np.arange(nd)[:, None]
        kin_grid = (Kinematics(*(None if f is None else f[None, :] for f in sh.kin_grid[self.widx[0]]))
                    if self.one_wave else take(sh.stacked("kin_grid"), self.widx))
        u2, T2, A2 = self.terms(seg, g2, kin_grid, turn=True)
        G = np.repeat(np.arange(nd), npose)
        ph = np.tile(sh.grid, nd)
        U = u2.ravel()
        T = T2.reshape(4, -1)
        A = None if A2 is None else A2.ravel()
        lo, hi = self.bounds[seg]
        jump = hi - lo
        active = jump > 1e-9 * self.T["l3"]
        w = np.linspace(0.0, 1.0, split + 1)[1:-1]
        # each level looks only into the sub-grids of the intervals the level before found hidden (the
        # intervals elsewhere do not change): the rows of (Gl, phl, Tl, Al) are sequences of poses
        Gl, phl, Tl, Al = G[None, :], ph[None, :], T[:, None, :], None if A is None else A[None, :]
        new_G, new_ph, new_U, new_T = [], [], [], []
        for _ in range(levels):
            rows, m = Gl.shape
            Hl = Tl.min(axis=0)
            g_flat = Gl.ravel()
            hid = hidden_intervals(Tl.reshape(4, -1), Hl.ravel(), phl.ravel(), jump[g_flat[:-1]],
                                   None if Al is None else Al.ravel())
            # intervals within a row (a sequence) and of one design
            hid = np.concatenate((hid, [False])).reshape(rows, m)[:, :-1] & (Gl[:, :-1] == Gl[:, 1:]) & active[Gl[:, :-1]]
            if not hid.any():
                break
            ri, ci = np.nonzero(hid)
            gi = Gl[ri, ci]
            order_h = np.argsort(gi, kind="stable")
            ri, ci, gi = ri[order_h], ci[order_h], gi[order_h]
            Hh = np.maximum(Hl[ri, ci], Hl[ri, ci + 1])
            over = np.nonzero(np.bincount(gi, minlength=nd) > max_intervals)[0]
            if over.size:
                keep = np.ones(len(gi), dtype=bool)
                for dd in over:
                    sel = np.nonzero(gi == dd)[0]
                    closest = np.argsort(-Hh[sel], kind="stable")[:max_intervals]
                    mk = np.zeros(len(sel), dtype=bool)
                    mk[closest] = True
                    keep[sel] = mk
                ri, ci, gi = ri[keep], ci[keep], gi[keep]
            a0, a1 = phl[ri, ci], phl[ri, ci + 1]
            new = a0[:, None] + (a1 - a0)[:, None] * w[None, :]
            gnew = np.repeat(gi, len(w))
            unew, Tnew, Anew = self.terms(seg, gnew, self.kin(new.ravel(), gnew), turn=True)
            new_G.append(gnew)
            new_ph.append(new.ravel())
            new_U.append(unew)
            new_T.append(Tnew)
            k = len(gi)
            Gl = np.repeat(gi, split + 1).reshape(k, split + 1)
            phl = np.column_stack((a0, new, a1))
            Tl = np.concatenate([Tl[:, ri, ci][:, :, None], Tnew.reshape(4, k, len(w)), Tl[:, ri, ci + 1][:, :, None]],
                                axis=2)
            if Al is not None:
                Al = np.column_stack((Al[ri, ci], Anew.reshape(k, len(w)), Al[ri, ci + 1]))
        if new_G:
            # the new poses sorted by (design, pose), then merged into the grid (the same for every design)
            gn, pn = np.concatenate(new_G), np.concatenate(new_ph)
            new = np.lexsort((pn, gn))
            order = merged_order(len(G), new, gn[new] * npose + np.searchsorted(sh.grid, pn[new], side="right"))
            G, ph = np.concatenate((G, gn)), np.concatenate((ph, pn))
            U = np.concatenate((U, *new_U))
            H = np.concatenate([T.min(axis=0), *(t.min(axis=0) for t in new_T)])    # the least condition
            G, ph, U, H = G[order], ph[order], U[order], H[order]
        else:
            H = T.min(axis=0)
        inside = np.nan_to_num(H, nan=-1.0) >= 0.0
        step = G[1:] != G[:-1]
        first, last = np.concatenate(([True], step)), np.concatenate((step, [True]))
        start = np.nonzero(inside & ~(np.concatenate(([False], inside[:-1])) & ~first))[0]
        end = np.nonzero(inside & ~(np.concatenate((inside[1:], [False])) & ~last))[0]
        if start.size == 0:                            # no design has a contact on this segment
            return None
        # the ends of the runs that are not the ends of the pose range, refined
        has_lo, has_hi = ~first[start], ~last[end]
        s_in, e_in = start[has_lo], end[has_hi]
        a = np.concatenate((ph[s_in - 1], ph[e_in]))
        b = np.concatenate((ph[s_in], ph[e_in + 1]))
        gr = np.concatenate((G[s_in], G[e_in]))
        return {"seg": seg, "G": G, "ph": ph, "U": U, "first": first, "last": last, "start": start, "end": end,
                "has_lo": has_lo, "has_hi": has_hi, "a": a, "b": b, "gr": gr}

    def seg_knots(self, r, roots):
        """The knots of segment r["seg"]'s runs (`seg_runs`; the second stage of `pieces`): each run's grid
        poses and its ends refined to the poses roots, sorted, with their u and kind; and the knots where
        u(phi1) turns (`move_turns` moves them to the exact extrema)."""
        seg, G, ph, U, start, end, has_lo, has_hi, gr = (r[k] for k in ("seg", "G", "ph", "U", "start", "end",
                                                                      "has_lo", "has_hi", "gr"))
        u_roots = self.contact_u(seg, gr, self.kin(roots, gr, pose=False), point=False)[0]
        # what ends each refined run end: the condition that is zero there
        root_kind = 1 + np.argmin(np.abs(self.terms(seg, gr, self.kin(roots, gr))[1]), axis=0)
        nrun = len(start)
        run_of_root = np.concatenate((np.nonzero(has_lo)[0], np.nonzero(has_hi)[0]))
        # knots: the run's grid poses and its refined ends, sorted, duplicates removed (np.unique)
        lens = end - start + 1
        run_of_grid = np.repeat(np.arange(nrun), lens)
        gidx = np.arange(lens.sum()) - np.repeat(np.cumsum(lens) - lens, lens) + np.repeat(start, lens)
        kr = np.concatenate((run_of_grid, run_of_root))
        kph = np.concatenate((ph[gidx], roots))
        ku = np.concatenate((U[gidx], u_roots))
        kk = np.concatenate((np.zeros(len(gidx), dtype=int), root_kind))
        order = np.lexsort((kph, kr))
        kr, kph, ku, kk = kr[order], kph[order], ku[order], kk[order]
        keep = np.concatenate(([True], (np.diff(kph) != 0.0) | (np.diff(kr) != 0)))
        kind = np.zeros(int(keep.sum()), dtype=int)              # a refined end coinciding with a grid pose
        np.maximum.at(kind, np.cumsum(keep) - 1, kk)             # is still that end
        kr, kph, ku = kr[keep], kph[keep], ku[keep]
        rgid = G[start]
        kg = rgid[kr]
        ku = self.on_segment(seg, kg, ku)
        # a run that ends where its contact reaches an end of the segment ends there exactly (its pose is a
        # root to CONTACT_XTOL)
        ku = np.where(kind == 1, self.bounds[seg][0][kg], np.where(kind == 2, self.bounds[seg][1][kg], ku))
        # turning points of u(phi1), each moved to the exact extremum
        du = np.sign(np.diff(ku))
        same = kr[1:] == kr[:-1]
        du = np.where(same, du, np.nan)
        interior = np.nonzero(same[1:] & same[:-1])[0] + 1      # knot j with j-1, j+1 in its run
        dl, dr = du[interior - 1], du[interior]
        turn = interior[(dr != 0) & (dl != 0) & (dr != dl)]
        return {"seg": seg, "kr": kr, "kph": kph, "ku": ku, "kind": kind, "kg": kg, "turn": turn,
                "sgn": du[turn - 1]}

    def move_turns(self, knots) -> None:
        """Move every turning knot of u(phi1) of `seg_knots` (all segments) to the exact extremum, in place:
        a bounded minimum of -/+u between its neighbours, all segments together. A turn right after another
        uses the moved knot as its bracket: chains are solved link after link."""
        for kn in knots:
            turn = kn["turn"]
            kn["chain"] = chain = np.zeros(len(turn), dtype=int)
            for j in range(1, len(turn)):
                if turn[j] - 1 == turn[j - 1]:
                    chain[j] = chain[j - 1] + 1
        for level in range(max((int(kn["chain"].max()) + 1 for kn in knots if len(kn["turn"])), default=0)):
            sel = [kn["chain"] == level for kn in knots]
            tj = [kn["turn"][m] for kn, m in zip(knots, sel)]
            sg = np.concatenate([kn["sgn"][m] for kn, m in zip(knots, sel)])
            gt = np.concatenate([kn["kg"][t] for kn, t in zip(knots, tj)])
            st = np.concatenate([np.full(len(t), kn["seg"]) for kn, t in zip(knots, tj)])
            lo = np.concatenate([kn["kph"][t - 1] for kn, t in zip(knots, tj)])
            hi = np.concatenate([kn["kph"][t + 1] for kn, t in zip(knots, tj)])

            def neg_u(x, idx):
                return by_segment(st[idx], lambda seg, k: -sg[idx[k]] * self.contact_u(
                    seg, gt[idx[k]], self.kin(x[k], gt[idx[k]], pose=False), point=False)[0])

            xf, fx = bounded_minima(neg_u, lo, hi, xatol=1e-13, subset=True)
            cuts = np.cumsum([0, *(len(t) for t in tj)])
            for kn, t, c0, c1 in zip(knots, tj, cuts[:-1], cuts[1:]):
                kn["kph"][t] = xf[c0:c1]
                kn["ku"][t] = self.on_segment(kn["seg"], gt[c0:c1], -sg[c0:c1] * fx[c0:c1])

    @staticmethod
    def seg_pieces(kn) -> dict:
        """The monotone pieces of a segment's knots (`seg_knots`, turns moved): flat knots (ph, u, kind) and per
        piece its design, first and last knot and run."""
        seg, kr, kph, ku, kind, kg, turn = (kn[k] for k in ("seg", "kr", "kph", "ku", "kind", "kg", "turn"))
        is_turn = np.zeros(len(kph), dtype=bool)
        is_turn[turn] = True
        kind[is_turn] = KNOT_TURN
        # pieces: between consecutive cuts (a run's ends and its turns)
        new_run = kr[1:] != kr[:-1]
        cut = is_turn | np.concatenate(([True], new_run)) | np.concatenate((new_run, [True]))
        c = np.nonzero(cut)[0]
        pair = kr[c[1:]] == kr[c[:-1]]
        p_start, p_end = c[:-1][pair], c[1:][pair]
        return {"gid": kg[p_start], "seg": np.full(len(p_start), seg), "start": p_start, "end": p_end,
                "ph": kph, "u": ku, "kind": kind, "run": kr[p_start]}

    def zones(self, P, KPH) -> dict:
        """Zone metrics of every design (MODEL.md §5): the lengths from the pieces' u-ranges (covered once,
        twice); the blank zone and the poses with contact from their pose spans.
        Returns {"metrics": {(name, None): (nd,)}, "zones": [Zones] a design}."""
        nd = self.nd
        names = ("conjugate_length_convex_mm", "conjugate_length_tangent_mm", "conjugate_length_concave_mm")
        out = {k: np.zeros(nd) for k in (*ZONE_KEYS, "blank_zone_deg", "contact_poses_deg", "teeth_in_contact")}
        order = np.argsort(P["gid"], kind="stable")
        bounds = np.searchsorted(P["gid"][order], np.arange(nd + 1))
        lo, hi, seg = P["lo"].tolist(), P["hi"].tolist(), P["seg"].tolist()
        span = self.phi(np.c_[KPH[P["start"]], KPH[P["end"]]], P["gid"][:, None]).tolist()
        zones = []
        for d in range(nd):
            ps = order[bounds[d]:bounds[d + 1]].tolist()
            by = tuple(measure_covered([(lo[p], hi[p]) for p in ps if seg[p] == s], 1) for s in range(3))
            secondary = measure_covered([(lo[p], hi[p]) for p in ps], 2)
            union = union_intervals([tuple(span[p]) for p in ps])
            gaps = [(union[i][1], union[i + 1][0]) for i in range(len(union) - 1)]
            widest = max(gaps, key=lambda g: g[1] - g[0]) if gaps else None
            z = Zones(conjugate_length=float(sum(by)), by_segment=by, secondary_length=secondary,
                      blank_zone=float(widest[1] - widest[0]) if widest else 0.0, blank_between=widest,
                      contact_poses=float(sum(b - a for a, b in union)), pose_intervals=tuple(union))
            zones.append(z)
            out["conjugate_length_mm"][d] = z.conjugate_length
            for s in range(3):
                out[names[s]][d] = by[s]
            out["secondary_length_mm"][d] = secondary
            out["blank_zone_deg"][d] = math.degrees(z.blank_zone)
            out["contact_poses_deg"][d] = math.degrees(z.contact_poses)
            out["teeth_in_contact"][d] = teeth_in_contact(self.sh.z_f, z.contact_poses)
        return {"metrics": {(k, None): v for k, v in out.items()}, "zones": zones}

    def flank_points(self, P) -> FlankPoints:
        """The flank points of every design at which contacts are reported: a uniform grid on the flank
        plus every junction and every end of a contact piece, as a padded (nd, L) array (inf beyond each
        row's end), with where each comes from (`FlankPoints`)."""
        nd, n = self.nd, self.sh.numerics.n_flank
        l3 = self.T["l3"]
        cnt = np.bincount(P["gid"], minlength=nd)
        m = 2 + 2 * (cnt.max() if nd else 0)
        extra = np.full((nd, m), np.inf)
        extra[:, 0], extra[:, 1] = self.T["l1"], self.T["l2"]
        order = np.argsort(P["gid"], kind="stable")
        rank = np.arange(len(order)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        g = P["gid"][order]
        extra[g, 2 + 2 * rank] = P["lo"][order]
        extra[g, 3 + 2 * rank] = P["hi"][order]
        # where each point comes from (for the derivatives): a column of [grid (n), l1, l2, piece ends]
        extra_piece = np.full((nd, m), -1)
        extra_piece[g, 2 + 2 * rank] = order
        extra_piece[g, 3 + 2 * rank] = order
        u = np.c_[np.linspace(0.0, l3, n, axis=-1), extra]
        src = np.argsort(u, axis=1, kind="stable")
        u = np.take_along_axis(u, src, axis=1)
        with np.errstate(invalid="ignore"):
            keep = np.c_[np.ones(nd, dtype=bool), np.diff(u, axis=1) > 1e-9 * l3[:, None]] & np.isfinite(u)
        L = keep.sum(axis=1)
        FP = np.full((nd, L.max()), np.inf)
        inside = np.arange(FP.shape[1])[None, :] < L[:, None]
        FP[inside] = u[keep]
        FSRC = np.full(FP.shape, -1)
        FSRC[inside] = src[keep]
        return FlankPoints(FP, FSRC, extra_piece)

    def contacts(self, P, KPH, KU, F: FlankPoints):
        """Every contact of every flank point F (`flank_points`) of every design (the roots on each piece
        that covers it), as flat arrays in (design, u, pose) order: gid, u, seg, branch (1: primary), phi1,
        x2, y2, curve (of its piece), src (where its flank point comes from, for the derivatives), k (its
        flank point's index, in F.u's row)."""
        FP = F.u
        rows = FP[P["gid"]]
        ilo = (rows < P["lo"][:, None]).sum(axis=1)
        ihi = (rows <= P["hi"][:, None]).sum(axis=1)
        cnt = ihi - ilo
        npc = len(cnt)
        qp = np.repeat(np.arange(npc), cnt)
        qk = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt) + ilo[qp]
        qu = FP[P["gid"][qp], qk]
        qsrc = F.src[P["gid"][qp], qk]
        # each piece's knots in ascending u
        nk = P["end"] - P["start"] + 1
        asc = KU[P["end"]] >= KU[P["start"]]
        kp = np.repeat(np.arange(npc), nk)
        pos = np.arange(nk.sum()) - np.repeat(np.cumsum(nk) - nk, nk)
        kidx = np.where(asc[kp], P["start"][kp] + pos, P["end"][kp] - pos)
        uu, ff = KU[kidx], KPH[kidx]
        koff = np.cumsum(nk) - nk
        ss = group_searchsorted(uu, koff, nk, qu, qp, side="right")       # within each piece
        k = np.clip(ss - 1, 0, nk[qp] - 2) + koff[qp]
        a, b, ua, ub = ff[k], ff[k + 1], uu[k], uu[k + 1]
        exact_a, exact_b = qu == ua, qu == ub
        ta = np.where(exact_a, a, np.where(exact_b, b, np.minimum(a, b)))
        tb = np.where(exact_a, a, np.where(exact_b, b, np.maximum(a, b)))
        root = ta.copy()
        qg, qs = P["gid"][qp], P["seg"][qp]
        # the values at the brackets' ends are the knots' u (the same formulas at the same poses)
        fa_all = np.where(ta == a, ua, ub) - qu
        fb_all = np.where(tb == a, ua, ub) - qu
        # the roots of all three segments together (one call a segment each round)
        m = np.nonzero(ta != tb)[0]
        gm, sm, target = qg[m], qs[m], qu[m]

        def fun(x, idx):
            def residual(seg, k):
                g = gm[idx[k]]
                u = self.contact_u(seg, g, self.kin(x[k], g, pose=False), point=False)[0]
                return self.on_segment(seg, g, u) - target[idx[k]]
            return by_segment(sm[idx], residual)

        root[m] = bracketed_roots(fun, ta[m], tb[m], fa_all[m], fb_all[m], xtol=CONTACT_XTOL, subset=True)
        order = lexsort_small_groups(root, qg * FP.shape[1] + qk)   # by design, u (its flank point's index), pose
        g, u, phi1, src, curve, fk = qg[order], qu[order], root[order], qsrc[order], P["curve"][qp][order], qk[order]
        if g.size == 0:                                # no flank point of any design in a piece
            return {"gid": g, "u": u, "seg": g, "branch": g, "x2": u, "y2": u, "phi1": u, "src": g, "curve": g, "k": g}
        newg = np.r_[True, g[1:] != g[:-1]]
        # the same contact reached from two pieces (a junction or a turning point): keep one
        dup = np.r_[False, (np.diff(u) == 0.0) & (np.abs(np.diff(phi1)) < 1e-9)] & ~newg
        g, u, phi1, src, curve, fk = g[~dup], u[~dup], phi1[~dup], src[~dup], curve[~dup], fk[~dup]
        first = np.r_[True, (np.diff(u) != 0.0) | (g[1:] != g[:-1])]
        idx = np.arange(len(u))
        branch = idx - np.maximum.accumulate(np.where(first, idx, 0)) + 1
        seg, x1, y1 = self.flank_point(g, u)
        x2, y2 = to_s2(self.kin(phi1, g), x1, y1)
        return {"gid": g, "u": u, "seg": seg, "branch": branch, "x2": x2, "y2": y2, "phi1": phi1, "src": src,
                "curve": curve, "k": fk}

    def flank_point(self, g, u):
        """(segment, x1, y1) of the flank points u of designs g (`FlexsplineTooth.point`; broadcast together),
        each point worked out on its own segment only."""
        shape = np.broadcast_shapes(np.shape(g), np.shape(u))
        g, u = np.broadcast_to(g, shape).ravel(), np.broadcast_to(u, shape).ravel()
        seg = np.where(u <= self.T["l1"][g], 0, np.where(u <= self.T["l2"][g], 1, 2))
        xy = by_segment(seg, lambda s, k: segment_point(s, self.tooth(g[k], SEGMENT_FIELDS[s]), u[k])[:2], (2,))
        return seg.reshape(shape), xy[0].reshape(shape), xy[1].reshape(shape)

    def design_contacts(self, C, d) -> Contacts:
        """The contacts of design d as `Contacts` (for an Analysis)."""
        lo, hi = np.searchsorted(C["gid"], [d, d + 1])
        sl = slice(lo, hi)
        phi = self.phi(C["phi1"][sl], d)
        return Contacts(C["u"][sl], C["seg"][sl], C["branch"][sl], phi, C["phi1"][sl], C["x2"][sl], C["y2"][sl],
                        C["curve"][sl])

    def conjugate_profiles(self, C, prim):
        """The conjugate CS of every design (`spline.conjugate_profiles`: undercut parts removed),
        None where it has fewer than two points (the design is invalid: rule no_conjugate_profile); and
        the primary contacts that make the profiles, flat (those the fit and its derivatives read)."""
        g = prim["gid"]
        # phi(phi1) is a Fourier series an element: worked out where an Analysis reports it (full) only
        phi = self.phi(prim["phi1"], g) if self.full else np.full(len(g), np.nan)
        profiles = conjugate_profiles(g, self.nd, prim["u"], prim["k"], prim["x2"], prim["y2"], phi, prim["seg"],
                                      np.diff(prim["curve"]) == 0)
        cs, keep = [None] * self.nd, np.ones(len(g), dtype=bool)
        for d, conj in enumerate(profiles):
            if conj.undercut:           # the primaries of the profile: all but where it undercuts itself
                lo, hi = np.searchsorted(g, [d, d + 1])
                keep[lo:hi] = np.isin(prim["u"][lo:hi], conj.u)
            if len(conj.u) < 2:
                self.invalid[d] = "no_conjugate_profile"
                continue
            cs[d] = conj
        return cs, {k: v[keep] for k, v in prim.items()}

    def fit(self, cs, c) -> list:
        """The fitted CS of every design (MODEL.md §6; None where it does not exist, the reason in
        fitted_error), the circles of all designs by one batched Gauss-Newton (`circles.fit_circles`,
        each design's numbers its own); the deviations from the conjugate CS with full only. Where neither
        the backlash nor the full mode asks for it (a batch against a given CS only), none."""
        nd = self.nd
        if "fitted" not in self.profiles and not self.full:
            return [None] * nd
        g, seg = c["gid"], c["seg"]
        n1 = np.bincount(g[seg == 0], minlength=nd)
        n2 = np.bincount(g[seg == 2], minlength=nd)
        m = seg != 1
        K, rad = fit_circles(c["x2"][m], c["y2"][m], 2 * g[m] + (seg[m] == 2), 2 * nd)
        circles = np.c_[K[0][0::2], K[1][0::2], rad[0::2], K[0][1::2], K[1][1::2], rad[1::2]]
        if self.record:                           # the optima of the fits (the CS flank offset comes after)
            self.rec["circles"] = circles
        fitted = [None] * nd
        ok = []
        for d in range(nd):
            if cs[d] is None:
                continue
            try:
                check_fit_points(int(n1[d]), int(n2[d]))
                ok.append(d)
            except InvalidDesign as exc:
                self.fitted_error[d] = exc
        flanks = fitted_flanks(circles[ok], np.column_stack((self.band_lo, self.band_hi))[ok], np.column_stack((n1, n2))[ok],
                               np.array([self.designs[d].cs_offset for d in ok], dtype=float))
        return self.placed(ok, flanks, cs, fitted, self.fitted_error)

    def placed(self, ok, flanks, cs, out, errors) -> list:
        """out (a flank or None per design) with the flanks of the designs ok in their places, and their
        InvalidDesigns in errors; in full mode, each flank with its deviations from the design's conjugate CS
        (all at once: `spline.many_with_deviations`)."""
        for d, f in zip(ok, flanks):
            if isinstance(f, InvalidDesign):
                errors[d] = f
            else:
                out[d] = f
        if self.full:
            dd = [d for d, f in enumerate(out) if f is not None]
            for d, f in zip(dd, many_with_deviations([out[d] for d in dd], [cs[d] for d in dd])):
                out[d] = f
        return out

    def given(self, cs) -> list:
        """The given CS of every design (MODEL.md §10: `Design.given_cs`, offset by its cs_offset), None where
        the design has none or it does not make a flank in the design's band (the reason in given_error);
        with full, its deviations from the design's conjugate CS."""
        out = [None] * self.nd
        ok = []
        for d, design in enumerate(self.designs):
            if cs[d] is not None and design.given_cs is None:
                self.given_error[d] = InvalidDesign("no_given_cs", "analysis against a given CS needs circular.given")
            elif cs[d] is not None:
                ok.append(d)
        return self.placed(ok, given_flanks([self.designs[d] for d in ok]), cs, out, self.given_error)

    def basin(self, c):
        """(nd, 2): phi1 of each design's first and last primary contact (NaN: none)."""
        lo, hi = np.full(self.nd, np.inf), np.full(self.nd, -np.inf)
        np.minimum.at(lo, c["gid"], c["phi1"])
        np.maximum.at(hi, c["gid"], c["phi1"])
        out = np.c_[lo, hi]
        return np.where(np.isfinite(out), out, np.nan)

    # -- backlash, least gap, margin ---------------------------------------------------------------------------
    def backlash(self, prof, flanks, basin):
        """The backlash metrics of every design against CS profile prof, whose flanks (a table or None per
        design) are given ("fitted", "given": double circular arcs, the exact gap; "conjugate": the sampled
        one; either a source of `gaps`, recorded as rec["backlash"][prof]["source"]): (metrics {(name, prof):
        (nd,)}, what `parts` needs of them)."""
        nd, sh = self.nd, self.sh
        names = (*FITTED_KEYS, "interference_at_phi_deg", "least_gap_at_phi_deg", "engaged_pairs")
        out = {(name, prof): np.full(nd, np.nan) for name in names}
        dd = np.nonzero([f is not None for f in flanks])[0]
        if dd.size == 0:
            return out, None
        src = ExactGap(self, prof, flanks) if prof in EXACT_PROFILES else SampledGap(self, flanks)
        nj = len(sh.phi_j)
        rd, pose = src.pair_rows(dd)
        gp, fields = src.pairs(rd, pose)
        gp = gp.reshape(len(dd), 2 * nj)
        g_r, g_l = gp[:, :nj], gp[:, nj:]
        engaged = np.isfinite(g_r) & np.isfinite(g_l)
        blash = np.where(engaged, g_r + g_l, np.nan)
        stats = pair_stats(blash, engaged, sh.working)
        for k, name in enumerate(PAIR_STATS):
            out[(name, prof)][dd] = stats[:, k] * METRIC[name].scale
        out[("engaged_pairs", prof)][dd] = engaged.sum(axis=1)
        if self.record:
            self.rec.setdefault("backlash", {})[prof] = rec = {"dd": dd, "rows": rd, "pose": pose, "gap": gp.ravel(),
                                                               "source": src, **fields}
        # over the path: the grid, the ends of engagement and the zoomed local minima
        curve = src.curve(dd)
        lg = least_gaps(sh.gap_grid, curve, basin[dd], sh.numerics.contact_tolerance,
                        lambda r, x: src.at(dd[r], x), lambda r, x: src.overlap(dd[r], x), lambda r, x: src.zoom(dd[r], x))
        for name, v in (("interference_margin_um", lg.margin), ("least_gap_um", lg.least),
                        ("interference_at_phi_deg", self.phi(lg.margin_phi1, dd)),
                        ("least_gap_at_phi_deg", self.phi(lg.least_phi1, dd))):
            out[(name, prof)][dd] = v * METRIC[name].scale
        if self.tau > 0.0:
            els = smooth_margin_elements(lg)
            soft = {"backlash_max_um": soft_extremes(np.nonzero(engaged)[0], blash[engaged], len(dd), self.tau, "max"),
                    "interference_margin_um": soft_extremes(els[0], els[1], len(dd), self.tau, "min")}
            for name, v in soft.items():
                out[(name, prof)][dd] = v * METRIC[name].scale
            if self.record:
                rec["elements"] = (els[0], els[2], els[3])      # rows of dd, phi1, kind
        if self.record:
            rec.update(margin=(lg.margin_phi1, lg.margin_kind), least_gap=(lg.least_phi1, lg.least_kind))
        return out, {"dd": dd, "g_r": g_r, "g_l": g_l, "curve": curve, "lg": lg, "stats": stats}

    def design_curves(self, r) -> dict:
        """Per design (None without the CS profile): the backlash of each tooth pair (mm; NaN: not engaged) at
        the pairs' phi, and the right flank's gap over the path (mm) at the gap grid's phi (rad)."""
        out = [None] * self.nd
        if r is None:
            return out
        phi = self.phi(np.broadcast_to(self.sh.gap_grid, (len(r["dd"]), len(self.sh.gap_grid))), r["dd"][:, None])
        for i, d in enumerate(r["dd"]):
            out[d] = {"backlash": r["g_r"][i] + r["g_l"][i], "gap_phi": phi[i], "gap": r["curve"][i]}
        return out

    # -- the parts of an Analysis -------------------------------------------------------------------------
    def parts(self, P, KPH, KU, KK, zones, C, cs, fitted, given, results, roots) -> list:
        """Per design: the parts of `analysis.Analysis` (None for an invalid design)."""
        tol = self.sh.numerics.contact_tolerance
        out = [None] * self.nd
        order = np.argsort(P["gid"], kind="stable")
        bounds = np.searchsorted(P["gid"][order], np.arange(self.nd + 1))
        phi_j = self.sh.phi_j
        rows = {prof: {int(d): i for i, d in enumerate(r["dd"])} if r is not None else {}
                for prof, r in results.items()}
        # the poses each design's backlash reports in phi, and its candidates, of every profile at once
        ng = len(self.sh.gap_grid)
        per = {prof: (self.phi(least_gap_phi1(r["lg"]), r["dd"][:, None]),
                      self.phi(np.broadcast_to(self.sh.gap_grid, (len(r["dd"]), ng)), r["dd"][:, None]),
                      candidates_by_row(r["lg"], len(r["dd"]))) for prof, r in results.items() if r is not None}
        dc_length, dc_dist, dc_gid = double_contacts(C, cs, tol)
        for d in range(self.nd):
            if cs[d] is None:
                continue
            pieces = tuple(Piece(int(P["seg"][p]), KPH[P["start"][p]:P["end"][p] + 1].copy(),
                                 KU[P["start"][p]:P["end"][p] + 1].copy(),
                                 (KIND_NAMES[KK[P["start"][p]]], KIND_NAMES[KK[P["end"][p]]]), int(P["curve"][p]))
                           for p in order[bounds[d]:bounds[d + 1]])
            contacts = self.design_contacts(C, d)
            lo, hi = np.searchsorted(dc_gid, [d, d + 1])
            backlash = {}
            for prof in PROFILES:
                i = rows.get(prof, {}).get(d)
                if i is None:
                    backlash[prof] = None
                    continue
                r = results[prof]
                phis, curve_phi, own = per[prof]
                backlash[prof] = backlash_result(phi_j, r["g_r"][i], r["g_l"][i], r["stats"][i], r["lg"], i, own[i],
                                                 phis[i], curve_phi[i], r["curve"][i])
            out[d] = {"tooth": self.teeth[d], "pieces": pieces, "contacts": contacts, "zones": zones["zones"][d],
                      "double_contact_length": float(dc_length[d]), "secondary_distance": dc_dist[lo:hi],
                      "conjugate_cs": cs[d],
                      "fitted_cs": fitted[d], "fitted_error": self.fitted_error.get(d), "given_cs": given[d],
                      "given_error": self.given_error.get(d), "backlash": backlash, "root": roots[d]}
        return out


PAIR_STATS = ("backlash_max_um", "backlash_mean_um", "backlash_std_um", "backlash_cv", "backlash_working_mean_um",
              "backlash_working_max_um")     # `pair_stats`' columns


def pair_stats(backlash, engaged, working, d_backlash=None):
    """(rows, 6): `PAIR_STATS` of each row's engaged tooth pairs' backlash (rows, pairs) - max, mean, the
    population std about the mean (as numpy's), cv = std / mean - and the mean and max of the engaged pairs
    in the working zone (working (pairs,): MODEL.md §7); NaN where a row has no such pair.

    d_backlash (rows, pairs, n): the pairs' d/dp; then (stats, d_stats (rows, 6, n)): a max takes its active
    pair's derivative (the first of a tie), std's is 0 where std is 0, NaN where a row has no such pair."""
    def top_mean(use):
        n = use.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            top = np.max(np.where(use, backlash, -np.inf), axis=1)
            mean = np.sum(np.where(use, backlash, 0.0), axis=1) / n
        return np.where(n > 0, top, np.nan), np.where(n > 0, mean, np.nan), n

    top, mean, n = top_mean(engaged)
    w_use = engaged & working[None, :]
    w_top, w_mean, w_n = top_mean(w_use)
    with np.errstate(invalid="ignore", divide="ignore"):
        dev = np.where(engaged, backlash - mean[:, None], 0.0)
        std = np.where(n > 0, np.sqrt(np.sum(dev * dev, axis=1) / n), np.nan)
        cv = std / mean
    stats = np.column_stack((top, mean, std, cv, w_mean, w_top))
    if d_backlash is None:
        return stats

    def d_top_mean(use, count):
        rows = np.arange(len(use))
        active = np.argmax(np.where(use, backlash, -np.inf), axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            d_mean = np.sum(np.where(use[..., None], d_backlash, 0.0), axis=1) / count[:, None]
        none = (count == 0)[:, None]
        return np.where(none, np.nan, d_backlash[rows, active]), np.where(none, np.nan, d_mean)

    d_top, d_mean = d_top_mean(engaged, n)
    d_w_top, d_w_mean = d_top_mean(w_use, w_n)
    with np.errstate(invalid="ignore", divide="ignore"):
        d_dev = np.where(engaged[..., None], d_backlash - d_mean[:, None, :], 0.0)
        d_std = np.sum(dev[..., None] * d_dev, axis=1) / n[:, None] / std[:, None]
        d_std = np.where((std == 0)[:, None], 0.0, d_std)
        d_cv = (d_std * mean[:, None] - std[:, None] * d_mean) / (mean * mean)[:, None]
    d_stats = np.stack((d_top, d_mean, d_std, d_cv, d_w_mean, d_w_top), axis=1)
    return stats, np.where((n > 0)[:, None, None], d_stats, np.nan)


def double_contacts(C, cs, tol: float):
    """The double contact of every design (MODEL.md §6): the arc length of flank whose secondary contact
    (branch 2) lies within tol of the design's conjugate CS, trapezoid in u over neighbouring flank points
    (no flank point without a secondary contact between them), and each secondary contact's distance (mm)
    to it; all designs at once (`spline.profile_distances`). C: the contacts, flat in (design, u, pose)
    order. Returns (length (nd,), dist, gid: the secondary contacts' designs, in C's order); designs
    without a conjugate CS have none."""
    nd = len(cs)
    has = np.array([c is not None for c in cs], dtype=bool)
    g, u = C["gid"], C["u"]
    rank = np.cumsum(np.r_[True, (g[1:] != g[:-1]) | (u[1:] != u[:-1])]) - 1    # the (design, u) pairs' order
    sec = np.flatnonzero((C["branch"] == 2) & has[g])
    gs, us = g[sec], u[sec]
    dist = profile_distances([c for c in cs if c is not None], C["x2"][sec], C["y2"][sec],
                             (np.cumsum(has) - 1)[gs])
    close = (dist <= tol).astype(float)
    pair = (gs[1:] == gs[:-1]) & (np.diff(rank[sec]) == 1)
    length = np.bincount(gs[:-1], np.diff(us) * 0.5 * (close[:-1] + close[1:]) * pair, minlength=nd)
    return length, dist, gs
