"""The designs of a batch and what they share: the pose grids, the wave generators with their kinematics,
and the per-element gathers every stage of the engine reads.

    shared = Shared(numerics, z_f)               # the pose grids; the wave generators, built as designs come
    ds = Designs(shared, teeth, designs)         # the batch's tooth fields, r_c, band; the gathers

Only rho_a, rho_f and gamma vary within a batch, so the wave generator and the kinematics of every fixed
pose grid (the contact scan's poses, the tooth pairs' poses and the gap grid) are computed once
(`Shared`). The stages (`conjugate`, `contacts`, `profiles`, `gaps`, `backlash`, `parts`) work on flat
arrays over (design, ...) with a design id per element; `Designs` gives them each element's wave
generator, kinematics and tooth fields in one gather (`kin`, `phi`, `tooth`, `contact_u`, `terms`, ...),
so each design's numbers are those of its own analysis.
"""
from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np

from ..model.contact import HALF_PI, centre_velocity, segment_contact
from ..model.gap import TOOTH_CONSTANTS, tooth_constants
from ..model.profile import SEGMENT_FIELDS, FlexsplineTooth, by_segment, segment_point
from ..model.wave import Kinematics, build_wave, to_s2
from .gaps import take

TOOTH_FIELDS = ("rho_a", "rho_f", "gamma", "psi_a", "psi_d", "l1", "l2", "l3")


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
        key = (d.r_m, d.deflection, d.z_f, d.z_c, d.wave_generator, d.kinematics)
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


class Designs:
    """The designs (teeth) of a batch that share `shared`, as arrays over them: the tooth fields T (and the
    model's constants of the exact gap), r_c, the CS band, each segment's bounds in u and the arcs' mid
    angles; and the gathers of each element's wave generator, kinematics and tooth fields. Frozen after its
    constructor but for the cache of `tooth_rows`."""

    def __init__(self, shared: Shared, teeth: list[FlexsplineTooth], designs):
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
        if seg == 1:
            return u, terms, None
        return u, terms, np.arctan2(*centre_velocity(seg, self.tooth(gid, ("O_a", "O_f")), kin)[::-1])

    def on_segment(self, seg, gid, u):
        """Flank points u of designs gid on segment seg, clipped to its bounds, and within 1e-12 l3 of a
        bound put on it."""
        lo_b, hi_b = self.bounds[seg][0][gid], self.bounds[seg][1][gid]
        eps = 1e-12 * self.T["l3"][gid]
        u = np.minimum(np.maximum(u, lo_b), hi_b)                  # np.clip's
        return np.where(u - lo_b < eps, lo_b, np.where(hi_b - u < eps, hi_b, u))

    def flank_point(self, g, u):
        """(segment, x1, y1) of the flank points u of designs g (`FlexsplineTooth.point`; broadcast together),
        each point worked out on its own segment only."""
        shape = np.broadcast_shapes(np.shape(g), np.shape(u))
        g, u = np.broadcast_to(g, shape).ravel(), np.broadcast_to(u, shape).ravel()
        seg = np.where(u <= self.T["l1"][g], 0, np.where(u <= self.T["l2"][g], 1, 2))
        xy = by_segment(seg, lambda s, k: segment_point(s, self.tooth(g[k], SEGMENT_FIELDS[s]), u[k])[:2], (2,))
        return seg.reshape(shape), xy[0].reshape(shape), xy[1].reshape(shape)
