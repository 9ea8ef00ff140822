"""The analysis of `analysis.analyse` run for many designs at once (what `Objectives.evaluate` and
`.jacobian` run by default).

    fallback = drive(base, numerics, designs, chunk, rule, prepare, put)

Only rho_a, rho_f and gamma vary within a batch, so the wave generator and the kinematics of every fixed
pose grid (the contact scan's poses, the tooth pairs' poses and the gap grid) are computed once. Every
stage works on flat arrays over (design, ...) with a design id per element, and every root or minimum of
all designs is one vectorised call (`roots.bracketed_roots`, `roots.bounded_minima`), whose iterations are
elementwise, so each design's numbers are those of its own `analyse` (the same brackets, the same
formula functions of the model, the same circle fit `numerics.circles.fit_circles`).

It computes the zone lengths (ZONE_KEYS) and the fitted profile's backlash metrics (FITTED_KEYS). The
designs it does not handle go back to the caller with the reason: no conjugate profile, an undercut
conjugate CS, or any failure of the fitted profile (too few points, overlapping circles, not monotonic);
a whole chunk where the batched path raises (an error it does not expect: "batch_error"), and every
design where the wave generator does not exist.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..errors import InvalidDesign
from ..metrics import SUMMARY_METRICS
from ..model.contact import HALF_PI, centre_velocity, hidden_intervals, segment_contact
from ..model.gap import fitted_gap, fitted_overlap
from ..model.profile import FlexsplineTooth, segment_point
from ..model.spline import fitted_from_circles
from ..model.wave import Kinematics, build_wave, to_s2
from ..numerics.circles import fit_circles
from ..numerics.intervals import measure_covered
from ..numerics.roots import CONTACT_XTOL, bounded_minima, bracketed_roots
from .backlash import least_gaps

ZONE_KEYS = {"conjugate_length_mm": None, "conjugate_length_convex_mm": 0, "conjugate_length_tangent_mm": 1,
             "conjugate_length_concave_mm": 2, "secondary_length_mm": "sec"}
FITTED_KEYS = {name: short for short, name in SUMMARY_METRICS.items()}
TOOTH_FIELDS = ("rho_a", "rho_f", "gamma", "psi_a", "psi_d", "l1", "l2", "l3")
CONTACT_FIELDS = {0: ("O_a", "rho_a", "psi_a"), 1: ("gamma", "B", "l1"), 2: ("O_f", "rho_f", "l2", "gamma")}
GAP_BLOCK = 4096           # (design, pose) rows of the gap per block: 4096 x ~60 candidates, ~2 MB an array
CHUNK = 1000               # designs evaluated together (memory: the contact scan is 3 x 361 poses a design)

KNOT_TURN = 5              # knot kinds: 0 a grid pose (a run's end: the pose range's), 1-4 END_KINDS + 1, 5 a turn


def _take(kin: Kinematics, idx) -> Kinematics:
    return Kinematics(*(None if f is None else f[idx] for f in kin))


def _col(kin: Kinematics) -> Kinematics:
    return Kinematics(*(None if f is None else f[:, None] for f in kin))


def handles(keys) -> bool:
    """Whether the batch computes every metric key (name, CS profile or None) of keys."""
    return all((prof is None and name in ZONE_KEYS) or (prof == "fitted" and name in FITTED_KEYS)
               for name, prof in keys)


def drive(base, numerics, designs, chunk: int, rule: list, prepare, put, record: bool = False) -> dict:
    """Run the batch over designs (Design, or None: not finite) in chunks of `chunk`: each design that does
    not exist gets its rule (rule[i]); each chunk's `Batch` runs, prepare(batch, result) works out what
    the caller needs of it, and put(i, j, prepared) takes design i (the chunk's j-th). base and numerics:
    what every design shares (the wave generator and the resolutions). Returns the designs the batch
    leaves to the per-design path, with why: all of them where the wave generator does not exist, a
    chunk's where it raises (an error it does not expect: "batch_error"), and each design the batch
    hands back (`Batch.fallback`)."""
    n = len(designs)
    try:
        shared = Shared(base, numerics)
    except InvalidDesign as exc:              # the wave generator itself does not exist: per design
        return {i: exc.rule for i in range(n)}
    teeth, idx = [], []
    for i, d in enumerate(designs):
        if d is None:
            rule[i] = "not_finite"
            continue
        try:
            teeth.append(FlexsplineTooth.from_design(d))
            idx.append(i)
        except InvalidDesign as exc:
            rule[i] = exc.rule
    fallback: dict[int, str] = {}
    for s in range(0, len(idx), chunk):
        ids = idx[s:s + chunk]
        try:
            b = Batch(shared, teeth[s:s + chunk], record=record)
            res = b.run()
            prepared = prepare(b, res)
        except Exception as exc:  # noqa: BLE001 - a case the batched path does not handle: per design
            fallback.update({i: f"batch_error: {type(exc).__name__}: {exc}" for i in ids})
            continue
        for j, i in enumerate(ids):
            why = res["fallback"].get(j)
            if why is not None:
                fallback[i] = why
                continue
            put(i, j, prepared)
    return fallback


class Shared:
    """What every design of the batch shares: the wave, the pose grids and their kinematics."""

    def __init__(self, d, nm):
        self.design, self.numerics = d, nm
        self.wave = build_wave(d)
        self.band = d.band
        self.grid = np.linspace(-HALF_PI, HALF_PI, nm.n_pose)
        self.kin_grid = self.wave.kinematics(self.grid)
        j = np.arange(d.z_f // 4 + 1)
        self.phi1_j = self.wave.phi1_of_phi(j * 2.0 * math.pi / d.z_f)
        self.kin_pairs = self.wave.kinematics(np.r_[self.phi1_j, -self.phi1_j])
        self.gap_grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, nm.n_gap_pose)
        self.kin_gap = self.wave.kinematics(self.gap_grid)


class Batch:
    def __init__(self, shared: Shared, teeth: list[FlexsplineTooth], record: bool = False):
        self.sh, self.nd, self.teeth = shared, len(teeth), teeth
        arr = {f: np.array([getattr(t, f) for t in teeth]) for f in TOOTH_FIELDS}
        for f in ("O_a", "O_f", "B"):
            arr[f] = tuple(np.array([getattr(t, f)[i] for t in teeth]) for i in (0, 1))
        self.T = arr
        self.mid = {0: 0.5 * (arr["gamma"] + arr["psi_a"]), 2: 0.5 * (arr["gamma"] + arr["psi_d"])}
        self.bounds = {0: (np.zeros(self.nd), arr["l1"]), 1: (arr["l1"], arr["l2"]), 2: (arr["l2"], arr["l3"])}
        self.fallback: dict[int, str] = {}
        self.record, self.rec = record, {}

    # -- per-element tooth and formulas --------------------------------------------------------------------
    def tooth(self, gid, fields=None):
        """The tooth fields of the designs gid (any shape), as the model's formula functions read them
        (fields: only those)."""
        T = self.T
        want = TOOTH_FIELDS + ("O_a", "O_f", "B") if fields is None else fields
        return SimpleNamespace(**{f: (T[f][0][gid], T[f][1][gid]) if isinstance(T[f], tuple) else T[f][gid]
                                  for f in want})

    def contact_u(self, seg, gid, kin):
        """(u, x1, y1) of segment seg's contact at the poses of kin (`conjugate.segment_contact`)."""
        mid = self.mid[seg][gid] if seg != 1 else None
        with np.errstate(divide="ignore", invalid="ignore"):
            return segment_contact(seg, self.tooth(gid, CONTACT_FIELDS[seg]), kin, mid)

    def terms(self, seg, gid, kin, turn: bool = False):
        """u and the four margin terms of `ConjugateSolver.margin_terms` (with turn: and the angle of the
        arc's centre velocity, None for the line)."""
        u, x, y = self.contact_u(seg, gid, kin)
        x2, y2 = to_s2(kin, x, y)
        r = np.hypot(x2, y2)
        lo, hi = self.bounds[seg][0][gid], self.bounds[seg][1][gid]
        terms = np.stack([u - lo, hi - u, r - self.sh.band[0], self.sh.band[1] - r])
        if not turn:
            return u, terms
        return u, terms, (None if seg == 1 else np.arctan2(*centre_velocity(seg, self.tooth(gid), kin)[::-1]))

    def on_segment(self, seg, gid, u):
        lo_b, hi_b = self.bounds[seg][0][gid], self.bounds[seg][1][gid]
        eps = 1e-12 * self.T["l3"][gid]
        u = np.clip(u, lo_b, hi_b)
        return np.where(u - lo_b < eps, lo_b, np.where(hi_b - u < eps, hi_b, u))

    # -- the pipeline ------------------------------------------------------------------------------------------
    def run(self) -> dict:
        pieces = [self.seg_pieces(seg) for seg in range(3)]
        P = {k: np.concatenate([p[k] for p in pieces]) for k in ("gid", "seg", "start", "end")}
        offs = np.cumsum([0] + [len(p["ph"]) for p in pieces])
        P["start"] = P["start"] + np.repeat(offs[:-1], [len(p["gid"]) for p in pieces])
        P["end"] = P["end"] + np.repeat(offs[:-1], [len(p["gid"]) for p in pieces])
        KPH = np.concatenate([p["ph"] for p in pieces])
        KU = np.concatenate([p["u"] for p in pieces])
        KK = np.concatenate([p["kind"] for p in pieces])
        P["lo"] = np.minimum(KU[P["start"]], KU[P["end"]])
        P["hi"] = np.maximum(KU[P["start"]], KU[P["end"]])
        out = {"fallback": self.fallback}
        out.update(self.zones(P))
        prim = self.primary_contacts(P, KPH, KU)
        circles = self.fit(prim)
        out.update(self.backlash(circles, self.basin(prim)))
        if self.record:
            self.rec.update(P=P, KPH=KPH, KU=KU, KK=KK, prim=prim, tables=circles)
        return out

    def seg_pieces(self, seg, levels: int = 5, split: int = 24, max_intervals: int = 64):
        """The monotone pieces of segment seg of all designs (`ConjugateSolver.pieces` with `_seg_grid`):
        flat knots (ph, u) and per piece its design, first and last knot."""
        nd, sh = self.nd, self.sh
        npose = len(sh.grid)
        g2 = np.arange(nd)[:, None]
        u2, T2, A2 = self.terms(seg, g2, Kinematics(*(None if f is None else f[None, :] for f in sh.kin_grid)),
                                turn=True)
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
            hid = np.r_[hid, False].reshape(rows, m)[:, :-1] & (Gl[:, :-1] == Gl[:, 1:]) & active[Gl[:, :-1]]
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
            unew, Tnew, Anew = self.terms(seg, gnew, sh.wave.kinematics(new.ravel()), turn=True)
            new_G.append(gnew)
            new_ph.append(new.ravel())
            new_U.append(unew)
            new_T.append(Tnew)
            k = len(gi)
            Gl = np.repeat(gi, split + 1).reshape(k, split + 1)
            phl = np.c_[a0, new, a1]
            Tl = np.concatenate([Tl[:, ri, ci][:, :, None], Tnew.reshape(4, k, len(w)), Tl[:, ri, ci + 1][:, :, None]],
                                axis=2)
            if Al is not None:
                Al = np.c_[Al[ri, ci], Anew.reshape(k, len(w)), Al[ri, ci + 1]]
        if new_G:
            G, ph = np.r_[G, np.concatenate(new_G)], np.r_[ph, np.concatenate(new_ph)]
            U = np.r_[U, np.concatenate(new_U)]
            T = np.c_[T, np.concatenate(new_T, axis=1)]
            order = np.lexsort((ph, G))
            G, ph, U, T = G[order], ph[order], U[order], T[:, order]
        H = T.min(axis=0)
        inside = np.nan_to_num(H, nan=-1.0) >= 0.0
        first = np.r_[True, G[1:] != G[:-1]]
        last = np.r_[G[1:] != G[:-1], True]
        start = np.nonzero(inside & ~(np.r_[False, inside[:-1]] & ~first))[0]
        end = np.nonzero(inside & ~(np.r_[inside[1:], False] & ~last))[0]
        if start.size == 0:                            # no design has a contact on this segment
            none = np.zeros(0, dtype=int)
            return {"gid": none, "seg": none, "start": none, "end": none, "ph": np.zeros(0), "u": np.zeros(0),
                    "kind": none}
        # the ends of the runs that are not the ends of the pose range, refined
        has_lo, has_hi = ~first[start], ~last[end]
        s_in, e_in = start[has_lo], end[has_hi]
        a = np.r_[ph[s_in - 1], ph[e_in]]
        b = np.r_[ph[s_in], ph[e_in + 1]]
        gr = np.r_[G[s_in], G[e_in]]

        def margin(x, idx):
            return self.terms(seg, gr[idx], sh.wave.kinematics(x))[1].min(axis=0)

        roots = bracketed_roots(margin, a, b, xtol=CONTACT_XTOL, subset=True)
        u_roots = self.contact_u(seg, gr, sh.wave.kinematics(roots, pose=False))[0]
        # what ends each refined run end: the margin term that is zero there (ConjugateSolver._end_kind)
        root_kind = 1 + np.argmin(np.abs(self.terms(seg, gr, sh.wave.kinematics(roots))[1]), axis=0)
        nrun = len(start)
        run_of_root = np.r_[np.nonzero(has_lo)[0], np.nonzero(has_hi)[0]]
        # knots: the run's grid poses and its refined ends, sorted, duplicates removed (np.unique)
        lens = end - start + 1
        run_of_grid = np.repeat(np.arange(nrun), lens)
        gidx = np.arange(lens.sum()) - np.repeat(np.cumsum(lens) - lens, lens) + np.repeat(start, lens)
        kr = np.r_[run_of_grid, run_of_root]
        kph = np.r_[ph[gidx], roots]
        ku = np.r_[U[gidx], u_roots]
        kk = np.r_[np.zeros(len(gidx), dtype=int), root_kind]
        order = np.lexsort((kph, kr))
        kr, kph, ku, kk = kr[order], kph[order], ku[order], kk[order]
        keep = np.r_[True, (np.diff(kph) != 0.0) | (np.diff(kr) != 0)]
        kind = np.zeros(int(keep.sum()), dtype=int)              # a refined end coinciding with a grid pose
        np.maximum.at(kind, np.cumsum(keep) - 1, kk)             # is still that end
        kr, kph, ku = kr[keep], kph[keep], ku[keep]
        rgid = G[start]
        kg = rgid[kr]
        ku = self.on_segment(seg, kg, ku)
        # a run that ends where its contact reaches an end of the segment ends there exactly
        # (ConjugateSolver._end_u)
        ku = np.where(kind == 1, self.bounds[seg][0][kg], np.where(kind == 2, self.bounds[seg][1][kg], ku))
        # turning points of u(phi1), each moved to the exact extremum (ConjugateSolver._monotone)
        du = np.sign(np.diff(ku))
        same = kr[1:] == kr[:-1]
        du = np.where(same, du, np.nan)
        interior = np.nonzero(same[1:] & same[:-1])[0] + 1      # knot j with j-1, j+1 in its run
        dl, dr = du[interior - 1], du[interior]
        turn = interior[(dr != 0) & (dl != 0) & (dr != dl)]
        if turn.size:
            sgn_t = du[turn - 1]
            is_turn = np.zeros(len(kph), dtype=bool)
            is_turn[turn] = True
            # a turn right after another uses the moved knot as its bracket: solve chains in order
            chain = np.zeros(len(turn), dtype=int)
            for j in range(1, len(turn)):
                if turn[j] - 1 == turn[j - 1]:
                    chain[j] = chain[j - 1] + 1
            for level in range(chain.max() + 1):
                sel = chain == level
                tj, sg, gt = turn[sel], sgn_t[sel], kg[turn[sel]]

                def neg_u(x, idx, sg=sg, gt=gt):
                    return -sg[idx] * self.contact_u(seg, gt[idx], sh.wave.kinematics(x, pose=False))[0]

                xf, fx = bounded_minima(neg_u, kph[tj - 1], kph[tj + 1], xatol=1e-13, subset=True)
                kph[tj] = xf
                ku[tj] = self.on_segment(seg, gt, -sg * fx)
        else:
            is_turn = np.zeros(len(kph), dtype=bool)
        kind[is_turn] = KNOT_TURN
        # pieces: between consecutive cuts (a run's ends and its turns)
        cut = is_turn | np.r_[True, kr[1:] != kr[:-1]] | np.r_[kr[1:] != kr[:-1], True]
        c = np.nonzero(cut)[0]
        pair = kr[c[1:]] == kr[c[:-1]]
        p_start, p_end = c[:-1][pair], c[1:][pair]
        return {"gid": kg[p_start], "seg": np.full(len(p_start), seg), "start": p_start, "end": p_end,
                "ph": kph, "u": ku, "kind": kind}

    def zones(self, P) -> dict:
        """Zone lengths from the pieces' u-ranges (`ConjugateSolver.zones`, the same measure)."""
        out = {k: np.zeros(self.nd) for k in ZONE_KEYS}
        order = np.argsort(P["gid"], kind="stable")
        bounds = np.searchsorted(P["gid"][order], np.arange(self.nd + 1))
        lo, hi, seg = P["lo"].tolist(), P["hi"].tolist(), P["seg"].tolist()
        for d in range(self.nd):
            ps = order[bounds[d]:bounds[d + 1]].tolist()
            by = [measure_covered([(lo[p], hi[p]) for p in ps if seg[p] == s], 1) for s in range(3)]
            out["conjugate_length_mm"][d] = float(sum(by))
            for s in range(3):
                out[("conjugate_length_convex_mm", "conjugate_length_tangent_mm", "conjugate_length_concave_mm")[s]][d] = by[s]
            out["secondary_length_mm"][d] = measure_covered([(lo[p], hi[p]) for p in ps], 2)
        return {(k, None): v for k, v in out.items()}

    def flank_points(self, P):
        """`analysis.flank_points` of every design: a padded (nd, L) array (inf beyond each row's end)."""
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
        self.extra_piece = np.full((nd, m), -1)
        self.extra_piece[g, 2 + 2 * rank] = order
        self.extra_piece[g, 3 + 2 * rank] = order
        u = np.c_[np.linspace(0.0, l3, n, axis=-1), extra]
        src = np.argsort(u, axis=1, kind="stable")
        u = np.take_along_axis(u, src, axis=1)
        with np.errstate(invalid="ignore"):
            keep = np.c_[np.ones(nd, dtype=bool), np.diff(u, axis=1) > 1e-9 * l3[:, None]] & np.isfinite(u)
        L = keep.sum(axis=1)
        FP = np.full((nd, L.max()), np.inf)
        inside = np.arange(FP.shape[1])[None, :] < L[:, None]
        FP[inside] = u[keep]
        self.FSRC = np.full(FP.shape, -1)
        self.FSRC[inside] = src[keep]
        return FP, L

    def primary_contacts(self, P, KPH, KU):
        """The primary contact (branch 1) of every flank point of every design (`ConjugateSolver.contacts`),
        as flat arrays in (design, u) order: gid, u, seg, x2, y2."""
        sh = self.sh
        FP, L = self.flank_points(P)
        rows = FP[P["gid"]]
        ilo = (rows < P["lo"][:, None]).sum(axis=1)
        ihi = (rows <= P["hi"][:, None]).sum(axis=1)
        cnt = ihi - ilo
        npc = len(cnt)
        qp = np.repeat(np.arange(npc), cnt)
        qk = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt) + ilo[qp]
        qu = FP[P["gid"][qp], qk]
        qsrc = self.FSRC[P["gid"][qp], qk]
        # each piece's knots in ascending u
        nk = P["end"] - P["start"] + 1
        asc = KU[P["end"]] >= KU[P["start"]]
        kp = np.repeat(np.arange(npc), nk)
        pos = np.arange(nk.sum()) - np.repeat(np.cumsum(nk) - nk, nk)
        kidx = np.where(asc[kp], P["start"][kp] + pos, P["end"][kp] - pos)
        uu, ff = KU[kidx], KPH[kidx]
        koff = np.cumsum(nk) - nk
        # searchsorted(uu, sel, side="right") within each piece, by one merged sort
        allp, allv = np.r_[kp, qp], np.r_[uu, qu]
        allt = np.r_[np.zeros(len(kp), int), np.ones(len(qp), int)]
        order = np.lexsort((allt, allv, allp))
        cum = np.cumsum(allt[order] == 0)
        ss = np.empty(len(qp), dtype=int)
        qpos = order >= len(kp)
        ss[order[qpos] - len(kp)] = cum[qpos] - koff[allp[order[qpos]]]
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
        for seg in range(3):
            m = (qs == seg) & (ta != tb)
            if not m.any():
                continue
            gm, target = qg[m], qu[m]

            def fun(x, idx, seg=seg, gm=gm, target=target):
                u = self.contact_u(seg, gm[idx], sh.wave.kinematics(x, pose=False))[0]
                return self.on_segment(seg, gm[idx], u) - target[idx]

            root[m] = bracketed_roots(fun, ta[m], tb[m], fa_all[m], fb_all[m], xtol=CONTACT_XTOL, subset=True)
        order = np.lexsort((root, qu, qg))
        g, u, phi1, src = qg[order], qu[order], root[order], qsrc[order]
        if g.size == 0:                                # no flank point of any design in a piece
            return {"gid": g, "u": u, "seg": g, "x2": u, "y2": u, "phi1": u, "src": g}
        newg = np.r_[True, g[1:] != g[:-1]]
        dup = np.r_[False, (np.diff(u) == 0.0) & (np.abs(np.diff(phi1)) < 1e-9)] & ~newg
        g, u, phi1, src = g[~dup], u[~dup], phi1[~dup], src[~dup]
        first = np.r_[True, (np.diff(u) != 0.0) | (g[1:] != g[:-1])]
        g, u, phi1, src = g[first], u[first], phi1[first], src[first]
        seg, x1, y1 = self.flank_point(g, u)
        x2, y2 = to_s2(sh.wave.kinematics(phi1), x1, y1)
        return {"gid": g, "u": u, "seg": seg, "x2": x2, "y2": y2, "phi1": phi1, "src": src}

    def flank_point(self, g, u):
        """(segment, x1, y1) of the flank points u of designs g (`FlexsplineTooth.point`; any shape)."""
        t = self.tooth(g)
        seg = np.where(u <= t.l1, 0, np.where(u <= t.l2, 1, 2))
        parts = [segment_point(s, t, u) for s in range(3)]
        return seg, np.choose(seg, [p[0] for p in parts]), np.choose(seg, [p[1] for p in parts])

    def fit(self, c) -> dict:
        """The fitted CS of every design (`spline.fit_cs`), the circles by a batched Gauss-Newton."""
        nd = self.nd
        g = c["gid"]
        n_pts = np.bincount(g, minlength=nd)
        R = np.hypot(c["x2"], c["y2"])
        same = g[1:] == g[:-1]
        firstR = np.zeros(nd)
        firstR[g[::-1]] = R[::-1]
        up = same & (np.diff(R) > 1e-12 * firstR[g[1:]])
        undercut = np.bincount(g[1:][up], minlength=nd) > 0
        for d in np.nonzero(n_pts < 2)[0]:
            self.fallback[int(d)] = "no_conjugate_profile"
        for d in np.nonzero(undercut & (n_pts >= 2))[0]:
            self.fallback[int(d)] = "cs_undercut"
        seg = c["seg"]
        n1 = np.bincount(g[seg == 0], minlength=nd)
        n2 = np.bincount(g[seg == 2], minlength=nd)
        for d in np.nonzero((n1 < 5) | (n2 < 5))[0]:
            self.fallback.setdefault(int(d), "fitted_too_few_points")
        m = seg != 1
        grp = 2 * g[m] + (seg[m] == 2)
        K, rad = fit_circles(c["x2"][m], c["y2"][m], grp, 2 * nd)
        tables = [None] * nd
        for d in range(nd):
            if d in self.fallback:
                continue
            try:
                f = fitted_from_circles(None, self.sh.band, (K[0][2 * d], K[1][2 * d]), rad[2 * d],
                                        (K[0][2 * d + 1], K[1][2 * d + 1]), rad[2 * d + 1], (n1[d], n2[d]))
            except InvalidDesign as exc:
                self.fallback[d] = exc.rule
                continue
            tables[d] = f.table
        return tables

    def basin(self, c):
        """(nd, 2): phi1 of each design's first and last primary contact (NaN: none)."""
        lo, hi = np.full(self.nd, np.inf), np.full(self.nd, -np.inf)
        np.minimum.at(lo, c["gid"], c["phi1"])
        np.maximum.at(hi, c["gid"], c["phi1"])
        out = np.c_[lo, hi]
        return np.where(np.isfinite(out), out, np.nan)

    # -- backlash on the fitted CS ---------------------------------------------------------------------------
    def backlash(self, tables, basin) -> dict:
        nd, sh = self.nd, self.sh
        ok = np.array([t is not None for t in tables])
        dummy = next((t for t in tables if t is not None), None)
        out = {(name, "fitted"): np.full(nd, np.nan) for name in FITTED_KEYS}
        if dummy is None:
            return out
        tabs = [t if t is not None else dummy for t in tables]
        self.cs_K = np.array([t.constants for t in tabs])                  # (nd, 3, 5)
        self.cs_rt = np.array([t.r_tangent for t in tabs])                 # (nd, 2)
        self.cs_lo = np.array([t.span[0] for t in tabs])
        self.cs_hi = np.array([t.span[1] for t in tabs])
        dd = np.nonzero(ok)[0]
        nj = len(sh.phi1_j)
        # tooth pairs
        rd = np.repeat(dd, 2 * nj)
        pose = np.tile(np.arange(2 * nj), len(dd))
        ex = self.fitted_gap(rd, _take(sh.kin_pairs, pose), ("gap", "u", "seg", "kind"))
        gp = (self.sh.design.r_c * ex["gap"]).reshape(len(dd), 2 * nj)
        if self.record:
            self.rec["pairs"] = {"dd": dd, "rows": rd, "pose": pose, **ex}
        g_r, g_l = gp[:, :nj], gp[:, nj:]
        engaged = np.isfinite(g_r) & np.isfinite(g_l)
        blash = np.where(engaged, g_r + g_l, np.nan)
        for row, d in enumerate(dd):
            e = blash[row][engaged[row]]
            if e.size:
                for k, v in (("max", e.max()), ("mean", e.mean()), ("std", e.std())):
                    out[("backlash_" + k + "_um", "fitted")][d] = float(v) * 1e3
        # the least gap: the grid, the ends of engagement and the zoomed local minima
        ng = len(sh.gap_grid)
        rd = np.repeat(dd, ng)
        pose = np.tile(np.arange(ng), len(dd))
        curve = self.gap(rd, _take(sh.kin_gap, pose)).reshape(len(dd), ng)
        lg = least_gaps(sh.gap_grid, curve, basin[dd], sh.numerics.contact_tolerance,
                        lambda r, x: self.gap_at(dd[r], x), lambda r, x: self.overlap(dd[r], x),
                        lambda r, x: self.gap_slope(dd[r], x))
        out[("interference_margin_um", "fitted")][dd] = lg.margin * 1e3
        out[("least_gap_um", "fitted")][dd] = lg.least * 1e3
        if self.record:
            self.rec["least_gaps"] = {"dd": dd, "margin": (lg.margin_phi1, lg.margin_kind),
                                      "least_gap": (lg.least_phi1, lg.least_kind)}
        return out

    def fitted_gap(self, rd, kin, keys=("gap", "overlap")) -> dict:
        """`backlash.fitted_gap` of design rd[i] at the pose of kin[i], in blocks of GAP_BLOCK rows."""
        out = []
        for b0 in range(0, len(rd), GAP_BLOCK):
            sl = slice(b0, b0 + GAP_BLOCK)
            r = rd[sl]
            out.append(fitted_gap(self.tooth(r), _take(kin, sl), self.cs_K[r], self.cs_rt[r],
                                  self.cs_lo[r], self.cs_hi[r]))
        return {k: np.concatenate([o[k] for o in out]) for k in keys}

    def gap(self, rd, kin):
        """gap_R (mm) of design rd[i] at the pose of kin[i] (NaN where not engaged): `GapModel.gap`."""
        return self.sh.design.r_c * self.fitted_gap(rd, kin)["gap"]

    def overlap(self, rd, phi1):
        """`backlash.fitted_overlap` of designs rd at poses phi1."""
        return fitted_overlap(self.tooth(rd), self.sh.wave.kinematics(phi1), self.cs_lo[rd], self.cs_hi[rd])

    def gap_slope(self, rd, phi1):
        """(gap_R (mm), d gap_R / d phi1) of designs rd at poses phi1 (`GapModel.gap_slope`)."""
        out = self.fitted_gap(rd, self.sh.wave.kinematics(np.asarray(phi1, dtype=float)), ("gap", "slope"))
        return self.sh.design.r_c * out["gap"], self.sh.design.r_c * out["slope"]

    def gap_at(self, rd, phi1):
        return self.gap(rd, self.sh.wave.kinematics(np.asarray(phi1, dtype=float)))
