"""The gap of MODEL.md §7 at given poses, in closed form against the fitted CS (`fitted_gap`) and from
flank samples against a tabulated CS (`gap_candidates`)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..numerics.indexing import nonzero2, take2


def gap_candidates(x2, y2, lo_cs, hi_cs, theta_at):
    """The values the gap is the least of, for the FS flank samples x2, y2 (n_pose, n_u) in S2 against a CS
    flank spanning [lo_cs, hi_cs] (scalars, or one per pose), as (kind, values (n_engaged, m), index):

    - "sample": theta_CS(R) - theta_FS at each FS sample inside the common span (index: the sample);
    - "vertex": the parabola through the least sample and its neighbours (index: the middle sample);
    - "edge_lo", "edge_hi": the ends of the common span, the FS flank interpolated between the
      samples k-1 and k (index: k).
    Values are +inf where a candidate does not apply; the gap is r_c times the least of them. Only
    the poses where the flanks share radii (engaged) have a gap: the candidates are theirs, a row each
    (np.nonzero(engaged)). theta_at(R, rows): theta_CS at radii R (n_rows, m) of the poses `rows`.
    Returns (candidates, engaged)."""
    n, n_u = x2.shape
    R_all = np.hypot(x2, y2)
    lo_all = np.maximum(R_all.min(axis=1), lo_cs)
    hi_all = np.minimum(R_all.max(axis=1), hi_cs)
    engaged = hi_all >= lo_all
    e = np.nonzero(engaged)[0]
    if len(e) == n:                                    # all engaged: no copies of the samples
        R, th, lo, hi = R_all, np.arctan2(x2, y2), lo_all, hi_all
    else:
        R, th, lo, hi = R_all[e], np.arctan2(x2[e], y2[e]), lo_all[e], hi_all[e]
    # theta_CS at the samples' radii and at the span's two ends, in one call
    th_cs = theta_at(np.concatenate([R, lo[:, None], hi[:, None]], axis=1), e)
    inside = (R >= lo[:, None]) & (R <= hi[:, None])
    dm = np.where(inside, th_cs[:, :n_u] - th, np.inf)
    k = np.argmin(dm, axis=1) if len(e) else np.zeros(0, int)
    rows = np.arange(len(e))
    kk = np.minimum(np.maximum(k, 1), n_u - 2)
    y0, y1, y2 = take2(dm, rows, kk + AROUND)
    with np.errstate(invalid="ignore"):
        curv = y0 - 2.0 * y1 + y2
        vertex = y1 - (y2 - y0) ** 2 / (8.0 * curv)
    ok = (k == kk) & np.isfinite(y0) & np.isfinite(y2) & (curv > 0.0)
    out = [("sample", dm, None), ("vertex", np.where(ok, vertex, np.inf)[:, None], kk)]
    for name, edge, th_edge in (("edge_lo", lo, th_cs[:, n_u]), ("edge_hi", hi, th_cs[:, n_u + 1])):
        val, ke = _edge_value(R, th, edge, th_edge)
        out.append((name, val[:, None], ke))
    return out, engaged


def active_candidate(cands, engaged):
    """(kind, index) of the least of each pose's `gap_candidates`, each (n_pose,): kind 0 a sample, 1 the
    vertex, 2 and 3 the span's lo and hi end; index the candidate's (the sample's, the middle sample's,
    the edge's k); (0, 0) where the flanks are not engaged."""
    j = np.argmin(np.concatenate([v for _, v, _ in cands], axis=1), axis=1)
    n_s = cands[0][1].shape[1]
    kind_e = np.where(j < n_s, 0, j - n_s + 1)
    idx_e = j.copy()
    for c in (1, 2, 3):
        idx_e = np.where(kind_e == c, cands[c][2], idx_e)
    kind, idx = np.zeros(len(engaged), dtype=int), np.zeros(len(engaged), dtype=int)
    kind[engaged], idx[engaged] = kind_e, idx_e
    return kind, idx


def sampled_gap(x2, y2, lo_cs, hi_cs, theta_at, r_c):
    """gap_R (mm) from the FS flank samples x2, y2 (n_pose, n_u) in S2 against a tabulated CS flank
    spanning [lo_cs, hi_cs] (`gap_candidates`: the least of its candidates times r_c, a scalar or one a
    pose), NaN where the flanks share no radius."""
    cands, engaged = gap_candidates(x2, y2, lo_cs, hi_cs, theta_at)
    best = cands[0][1].min(axis=1) if cands[0][1].shape[1] else np.full(len(cands[0][1]), np.inf)
    for _, v, _ in cands[1:]:
        best = np.minimum(best, v[:, 0])
    out = np.full(len(engaged), np.nan)
    out[engaged] = (r_c[engaged] if np.ndim(r_c) else r_c) * best
    return out


def sampled_overlap(x2, y2, lo_cs, hi_cs):
    """The length of the common radial span of the FS flank samples x2, y2 (n_pose, n_u) and a CS flank
    spanning [lo_cs, hi_cs] (negative: none)."""
    R = np.hypot(x2, y2)
    return np.minimum(R.max(axis=1), hi_cs) - np.maximum(R.min(axis=1), lo_cs)


def _edge_value(R, th, edge, theta_cs_edge):
    n = R.shape[1]
    k = np.minimum(np.maximum((R > edge[:, None]).sum(axis=1), 1), n - 1)   # R[k-1] > edge >= R[k] where monotone
    rows = np.arange(R.shape[0])
    Ra, Rb = take2(R, rows, k + BEFORE)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.minimum(np.maximum((Ra - edge) / (Ra - Rb), 0.0), 1.0)     # np.clip's, in two calls less
    th_a, th_b = take2(th, rows, k + BEFORE)
    th_fs = th_a + w * (th_b - th_a)
    val = theta_cs_edge - th_fs
    valid = (Ra >= edge) & (Rb <= edge) & np.isfinite(val)
    return np.where(valid, val, np.inf), k


# -- the exact gap against the fitted CS ----------------------------------------------------------------------
# The fitted CS is two circles and a line, and so is the FS flank in S2 at any pose (a rigid motion of
# it): the least of theta_CS(R) - theta_FS over the FS points whose radius lies in the CS span is at an
# end of a flank segment, where the flank crosses an end of the span, or where the FS flank, turned about
# O2, touches a CS piece (d/du = 0 there: the curves are tangent) - or, on the line against the CS line,
# where the flank crosses a CS tangent radius. Each of those points has a closed form; they are found per
# FS segment in S1 relative to O2 (a rotation about O2 changes none of the distances they follow from),
# kept where they lie on their segment, and the least theta_CS(R) - theta of them is the gap.
SPAN_TOL = 1e-9          # mm: a candidate this far outside the CS span (rounding) still counts
EXACT_KINDS = ("stationary", "span_lo", "span_hi")
SIGNS = np.array([1.0, -1.0]).reshape(2, 1, 1, 1)          # the two solutions of a cos a = c
# the segments and kinds of the candidates, in their order in _fitted_candidates: the convex, then the
# concave arc (each: 8 tangencies to the CS arcs, then 2 x (2 to the CS line, crossings of lo and hi,
# nearest and farthest)); the line (8 tangencies, the crossings of lo, hi and the two CS tangent radii,
# two roots each, nearest); the ends A, B, C, D
ARC_KINDS = np.r_[np.zeros(8, int), np.tile([0, 0, 1, 2, 0, 0], 2)]
LINE_KINDS = np.r_[np.zeros(8, int), [1, 2, 0, 0, 1, 2, 0, 0], [0]]
CAND_SEG = np.r_[np.zeros(20, int), np.full(20, 2), np.full(17, 1), [0, 0, 2, 2]]
CAND_KIND = np.r_[ARC_KINDS, ARC_KINDS, LINE_KINDS, np.zeros(4, int)]
EXTREME_ROWS = np.array([12, 13, 32, 33, 56, 57, 58, 59, 60])   # nearest, farthest of each arc; the line's foot; A-D
# The formulas here stack equal arrays with np.array (np.stack's result, in a quarter of its time on the
# few poses of a root finder's round). Column offsets that gather several columns of each row in one call
# (`take2`, a row of offsets each):
AROUND, BEFORE = np.arange(-1, 2)[:, None], np.arange(-1, 1)[:, None]    # k - 1, k, k + 1; k - 1, k
PIECE_FIELDS = np.arange(5)[:, None]                                      # a fitted piece's A, S, P, Q, W


def _as_rows(v, shape):
    """v as a float array of `shape` (broadcast where it is not one already)."""
    v = np.asarray(v, dtype=float)
    return v if v.shape == shape else np.broadcast_to(v, shape)


def _rows(t, n):
    """The tooth fields the exact gap reads, one row per pose (n,), with its `tooth_constants` (t's own
    where it has them: a batch works them out once a design)."""
    def b(v):
        return _as_rows(v, (n,))

    def b4(v):                                         # the ends: (4,) for one tooth, (4, n) a row each
        v = np.asarray(v, dtype=float)
        return v if v.shape == (4, n) else np.broadcast_to(v.reshape(4, -1), (4, n))
    ns = {f: b(getattr(t, f)) for f in ("rho_a", "rho_f", "gamma", "psi_a", "psi_d", "l1", "l2", "l3")}
    ns.update({f: tuple(b(c) for c in getattr(t, f)) for f in ("O_a", "O_f", "B")})
    const = ({f: getattr(t, f) for f in TOOTH_CONSTANTS} if hasattr(t, TOOTH_CONSTANTS[0])
             else tooth_constants(t))
    ns.update({f: (b4(v) if f.startswith("ends") else b(v)) for f, v in const.items()})
    return SimpleNamespace(**ns)


TOOTH_CONSTANTS = ("sin_gamma", "cos_gamma", "sin_psi_a", "cos_psi_a", "sin_psi_d", "cos_psi_d", "ends_x", "ends_y")


def tooth_constants(t) -> dict:
    """What the exact gap reads of a tooth beside its fields, the same at every pose: the sines and
    cosines of gamma, psi_a, psi_d, and the flank segments' ends A, B, C, D in S1 (ends_x, ends_y: (4, ...)).
    t's fields may be arrays (a tooth an element)."""
    ends_r = np.stack([t.rho_a, t.rho_a, -t.rho_f, -t.rho_f])
    ends_psi = np.stack([t.psi_a, t.gamma, t.gamma, t.psi_d])
    ends_cx = np.stack([t.O_a[0], t.O_a[0], t.O_f[0], t.O_f[0]])
    ends_cy = np.stack([t.O_a[1], t.O_a[1], t.O_f[1], t.O_f[1]])
    return {"sin_gamma": np.sin(t.gamma), "cos_gamma": np.cos(t.gamma), "sin_psi_a": np.sin(t.psi_a),
            "cos_psi_a": np.cos(t.psi_a), "sin_psi_d": np.sin(t.psi_d), "cos_psi_d": np.cos(t.psi_d),
            "ends_x": ends_cx + ends_r * np.cos(ends_psi), "ends_y": ends_cy + ends_r * np.sin(ends_psi)}


def _o2_in_s1(kin):
    """cos beta, sin beta and O2 in S1 at the poses of kin: M21^-1 (0, 0)."""
    beta = np.asarray(kin.beta, dtype=float)
    cb, sb = np.cos(beta), np.sin(beta)
    tx, ty = kin.rho * np.sin(kin.g), kin.rho * np.cos(kin.g)
    return cb, sb, -(cb * tx - sb * ty), -(sb * tx + cb * ty)


def _on_arc(dx, dy, sg, cg, s_end, c_end):
    """Whether the direction (dx, dy) ~ (cos psi, sin psi) lies within the arc's range psi in [gamma, psi_end]
    (shorter than pi; sg, cg, s_end, c_end: the sines and cosines of gamma and psi_end)."""
    return (cg * dy - sg * dx >= 0.0) & (dx * s_end - dy * c_end >= 0.0)


def _fitted_candidates(t, o2x, o2y, circles, d_line, lo, hi, rt):
    """Candidate points of the exact gap, relative to O2 in S1: (px, py, valid, seg, kind), each (m, n)
    but seg and kind (m,); kind indexes EXACT_KINDS (1, 2: where the flank crosses an end of the span).
    The candidates of a kind are worked out together, a row of the (m, n) arrays each."""
    sg, cg = t.sin_gamma, t.cos_gamma
    kc = np.array([c[0] for c in circles])                 # (2, n): the CS arcs' centre distances, radii
    rc = np.array([c[1] for c in circles])
    blocks = []
    for seg in (0, 2):
        blocks.append(_arc_candidates(seg, t, o2x, o2y, sg, cg, kc, rc, d_line, lo, hi))
    # the line: B + s (sin g, -cos g), 0 <= s <= l2 - l1; outward normal n = (cos g, sin g) = e(theta_n)
    wx, wy = t.B[0] - o2x, t.B[1] - o2y
    b = wx * sg - wy * cg
    df = wx * cg + wy * sg
    with np.errstate(invalid="ignore"):
        # tangent to a CS arc: the arc's centre at distance r from the turned line, on either side
        tr = SIGNS[:, 0] * rc                              # (2, 2, n): either side; CS arc
        c = (df + tr) / kc
        s_ = SIGNS * np.sqrt(1.0 - c * c)                  # (2, 2, 2, n): and the turn
        px_t = kc * (cg * c + sg * s_) - tr * cg
        py_t = kc * (sg * c - cg * s_) - tr * sg
        s_t = ((px_t - wx) * sg - (py_t - wy) * cg).reshape(8, -1)
        # at a radius (the span's ends, the CS tangent radii), and nearest to O2
        Rb = np.array([lo, hi, rt[:, 0], rt[:, 1]])
        q = np.sqrt(b * b - wx * wx - wy * wy + Rb * Rb)
    s_all = np.concatenate([s_t, -b + q, -b - q, -b[None]])
    blocks.append((wx + s_all * sg, wy - s_all * cg, (s_all >= 0.0) & (s_all <= t.l2 - t.l1)))
    # the ends of the segments: A, B, C, D
    blocks.append((t.ends_x - o2x, t.ends_y - o2y, np.ones(t.ends_x.shape, dtype=bool)))
    px = np.concatenate([bk[0] for bk in blocks])
    py = np.concatenate([bk[1] for bk in blocks])
    valid = np.concatenate([bk[2] for bk in blocks])
    return px, py, valid, CAND_SEG, CAND_KIND


def _arc_candidates(seg, t, o2x, o2y, sg, cg, kc, rc, d_line, lo, hi):
    """The candidates of `_fitted_candidates` on the FS arc seg (0 convex, 2 concave), the arc being
    centre + sgn rho (cos psi, sin psi) with psi from gamma to its end's angle: (px, py, on the arc), each
    (m, n), in the order of ARC_KINDS. Each is K + lam e(theta_K -+ a) (K: the centre, from O2; e(theta): the unit vector
    at theta, clockwise from +y), or, for a tangency to a CS arc, on the line of the two centres."""
    cx, cy = (t.O_a if seg == 0 else t.O_f)
    rho, sgn, s_end, c_end = ((t.rho_a, 1.0, t.sin_psi_a, t.cos_psi_a) if seg == 0 else
                              (t.rho_f, -1.0, t.sin_psi_d, t.cos_psi_d))
    kx, ky = cx - o2x, cy - o2y
    kn = np.hypot(kx, ky)
    ux, uy = kx / kn, ky / kn                              # e(theta_K)
    with np.errstate(invalid="ignore", divide="ignore"):
        # tangent to a CS arc: the turned centres |rho + r| or |rho - r| apart; the point on their line
        D = np.array([rho + rc, np.abs(rho - rc)])         # (2, 2, n): external, internal; CS arc
        sig = np.array([np.ones_like(rc), np.where(rho >= rc, 1.0, -1.0)])
        c = (kn * kn + kc * kc - D * D) / (2.0 * kn * kc)
        s = SIGNS * np.sqrt(1.0 - c * c)                   # (2, 2, 2, n): and the side
        vx = kc * (ux * c - uy * s) - kx                   # (2, 2, 2, n)
        vy = kc * (uy * c + ux * s) - ky
        f = ((sig * rho) / np.hypot(vx, vy)).reshape(8, -1)
        vx, vy = vx.reshape(8, -1), vy.reshape(8, -1)
        px_a, py_a = kx + f * vx, ky + f * vy
        # K + lam e(theta_K -+ a): tangent to the CS line (the centre at d +- rho from O2 along its
        # normal), crossing an end of the span (|p| = lo, hi), nearest to and farthest from O2 (a = 0)
        lam = np.array([-rho, rho, sgn * rho, sgn * rho, rho, -rho])
        c = np.array([(d_line + rho) / kn, (d_line - rho) / kn,
                      sgn * (lo * lo - kn * kn - rho * rho) / (2.0 * rho * kn),
                      sgn * (hi * hi - kn * kn - rho * rho) / (2.0 * rho * kn), np.ones_like(kn), np.ones_like(kn)])
        s = SIGNS[:, 0] * np.sqrt(1.0 - c * c)             # (2, 6, n)
        px_b = (kx + lam * (ux * c - uy * s)).reshape(12, -1)
        py_b = (ky + lam * (uy * c + ux * s)).reshape(12, -1)
    px, py = np.concatenate([px_a, px_b]), np.concatenate([py_a, py_b])
    return px, py, _on_arc(sgn * (px - kx), sgn * (py - ky), sg, cg, s_end, c_end)


def _u_of(t, seg, px, py):
    """Arc length u of the flank point (px, py) (in S1) of segment seg (arrays of one shape)."""
    psi_a = np.arctan2(py - t.O_a[1], px - t.O_a[0])
    psi_f = np.arctan2(t.O_f[1] - py, t.O_f[0] - px)
    two_pi = 2.0 * math.pi
    u0 = t.rho_a * (t.psi_a - (t.gamma + (psi_a - t.gamma) % two_pi))
    u2 = t.l2 + t.rho_f * ((psi_f - t.gamma + math.pi) % two_pi - math.pi)
    u1 = t.l1 + (px - t.B[0]) * t.sin_gamma - (py - t.B[1]) * t.cos_gamma
    u = np.where(seg == 0, u0, np.where(seg == 1, u1, u2))
    return np.clip(u, 0.0, t.l3)


def fitted_gap(t, kin, K, rt, lo, hi, keys=None):
    """The exact gap_R (rad of theta; times r_c: mm) of the right flank of tooth t at the poses of kin (n,)
    against the fitted CS: K (n, 3, 5) or (3, 5), its pieces' constants (`spline.FittedTable.constants`),
    rt its tangent radii, [lo, hi] its span (scalars or per pose). NaN where the flanks share no radius.
    Returns dict(gap, u, seg, kind (index of EXACT_KINDS): the active flank point; engaged; overlap (the
    common radial span's length, negative: none); u_rmin, seg_rmin, u_rmax, seg_rmax: the FS flank's
    points nearest to and farthest from O2; at the poses clearly not engaged, NaN, and the overlap of
    `fitted_overlap` - screened out first, unless fewer than EXACT_SCREEN poses ask for the gap and slope
    alone). keys: only those (None: all; the flank points' u are worked out only where asked
    for, and the slope)."""
    n = np.asarray(kin.beta).shape[0]
    keys = FITTED_GAP_KEYS if keys is None else tuple(keys)
    t = _rows(t, n)
    K, rt, lo, hi = _as_rows(K, (n, 3, 5)), _as_rows(rt, (n, 2)), _as_rows(lo, (n,)), _as_rows(hi, (n,))
    o2 = _o2_in_s1(kin)
    if n < EXACT_SCREEN and set(keys) <= {"gap", "slope"}:
        return _fitted_gap(t, kin, K, rt, lo, hi, o2, keys)       # a root finder's few poses: all worked out
    # the poses where the flank clearly shares no radius with the CS (fitted_overlap, the cheap span,
    # below -1e-9 mm: far beyond its difference from the span worked out here) are not engaged
    ov = fitted_overlap(t, kin, lo, hi, o2)
    work = np.nonzero(ov >= -1e-9)[0]
    if len(work) == n:
        return _fitted_gap(t, kin, K, rt, lo, hi, o2, keys)
    out = {k: np.full(n, np.nan) if k in ("gap", "slope", "u", "u_rmin", "u_rmax") else np.zeros(n, dtype=int)
           for k in keys if k not in ("engaged", "overlap")}
    out.update(engaged=np.zeros(n, dtype=bool), overlap=ov.copy())
    if len(work):
        sub = _fitted_gap(SimpleNamespace(**{f: (tuple(c[work] for c in v) if isinstance(v, tuple) else v[..., work])
                                             for f, v in vars(t).items()}),
                          type(kin)(*(None if f is None else np.asarray(f)[work] for f in kin)),
                          K[work], rt[work], lo[work], hi[work], tuple(v[work] for v in o2), keys)
        for k in out:
            out[k][work] = sub[k]
    return out


# from this many poses, fitted_gap screens out those clearly not engaged before it works out their candidates
# (the screen costs about what ~60 poses' candidates do); below it, where only the gap and its slope are
# asked for (a root finder's round), every pose is worked out: the same values, NaN where not engaged
EXACT_SCREEN = 128
FITTED_GAP_KEYS = ("gap", "slope", "u", "seg", "kind", "engaged", "overlap", "u_rmin", "seg_rmin", "u_rmax", "seg_rmax")


def _fitted_gap(t, kin, K, rt, lo, hi, o2, keys):
    """`fitted_gap` at poses of which none is clearly not engaged (every argument one row a pose; o2: their
    `_o2_in_s1`): the keys asked for, and engaged, overlap."""
    n = len(lo)
    beta = np.asarray(kin.beta, dtype=float)
    cb, sb, o2x, o2y = o2
    # a CS arc centred at distance W/2 from O2: Q = |K|^2 - r^2 (`fitted_piece_constants`); the line at Q
    circles = [(K[:, k, 4] * 0.5, np.sqrt(np.maximum(K[:, k, 4] ** 2 * 0.25 - K[:, k, 3], 0.0))) for k in (0, 2)]
    px, py, valid, seg, kind = _fitted_candidates(t, o2x, o2y, circles, K[:, 1, 3], lo, hi, rt)   # (m, n)
    R2 = px * px + py * py
    cols = np.arange(n)
    # the flank's extreme radii: among its ends and the points nearest to and farthest from O2
    ext_valid, ext_R2 = valid[EXTREME_ROWS], R2[EXTREME_ROWS]
    kmin = EXTREME_ROWS[np.argmin(np.where(ext_valid, ext_R2, np.inf), axis=0)]
    kmax = EXTREME_ROWS[np.argmax(np.where(ext_valid, ext_R2, -np.inf), axis=0)]
    overlap = np.minimum(np.sqrt(take2(R2, kmax, cols)), hi) - np.maximum(np.sqrt(take2(R2, kmin, cols)), lo)
    engaged = overlap >= 0.0
    with np.errstate(invalid="ignore"):
        inside = valid & (R2 >= ((lo - SPAN_TOL) ** 2)[None]) & (R2 <= ((hi + SPAN_TOL) ** 2)[None])
    c_i, r_i = nonzero2(inside)
    Ri = np.sqrt(take2(R2, c_i, r_i))
    rt_0, rt_1 = take2(rt, r_i, PIECE_FIELDS[:2])
    piece = (Ri < rt_0).astype(int) + (Ri < rt_1)
    Kf = K.reshape(n, 15)
    A, S, Pc, Q, W = take2(Kf, r_i, 5 * piece + PIECE_FIELDS)
    with np.errstate(invalid="ignore"):
        h_i = A + S * np.arccos((Pc * Ri * Ri + Q) / (W * Ri)) - (np.arctan2(take2(px, c_i, r_i), take2(py, c_i, r_i))
                                                                  + beta[r_i])
    h = np.full(R2.shape, np.inf)
    h.ravel()[c_i * n + r_i] = np.where(np.isfinite(h_i), h_i, np.inf)
    k = np.argmin(h, axis=0)
    Ra = np.sqrt(take2(R2, k, cols))
    ka = kind[k]
    ka = np.where((ka == 1) & (np.abs(Ra - lo) <= SPAN_TOL), 1, np.where((ka == 2) & (np.abs(Ra - hi) <= SPAN_TOL), 2, 0))
    out = {"gap": np.where(engaged, take2(h, k, cols), np.nan), "seg": seg[k], "kind": ka, "engaged": engaged,
           "overlap": overlap, "seg_rmin": seg[kmin], "seg_rmax": seg[kmax]}
    if {"u", "u_rmin", "u_rmax"} & set(keys):
        pick = np.array([k, kmin, kmax])
        u = _u_of(t, seg[pick], take2(px, pick, cols) + o2x, take2(py, pick, cols) + o2y)
        out.update(u=u[0], u_rmin=u[1], u_rmax=u[2])
    if "slope" in keys:
        slope = _gap_slope(t, kin, cb, sb, take2(px, k, cols), take2(py, k, cols), o2x, o2y, seg[k], ka, Kf, rt)
        out["slope"] = np.where(engaged, slope, np.nan)
    return out


def fitted_overlap(t, kin, lo, hi, o2=None):
    """The length of the common radial span of the right flank of tooth t at the poses of kin (n,) and the
    span [lo, hi] (negative: none): `fitted_gap`'s overlap, from the flank's points nearest to and
    farthest from O2 only (its ends, the arcs' points on the line through O2 and their centres, the
    line's foot), for the end-of-engagement roots. o2: the poses' `_o2_in_s1`, where worked out already."""
    t = _rows(t, np.asarray(kin.beta).shape[0])
    _, _, o2x, o2y = _o2_in_s1(kin) if o2 is None else o2
    sg, cg = t.sin_gamma, t.cos_gamma
    r2 = []
    for cx, cy, rho, sgn, s_end, c_end in ((t.O_a[0], t.O_a[1], t.rho_a, 1.0, t.sin_psi_a, t.cos_psi_a),
                                           (t.O_f[0], t.O_f[1], t.rho_f, -1.0, t.sin_psi_d, t.cos_psi_d)):
        kx, ky = cx - o2x, cy - o2y
        kn = np.hypot(kx, ky)
        for s in (1.0, -1.0):                          # along the line through O2 and the centre
            on = _on_arc(sgn * s * kx / kn, sgn * s * ky / kn, sg, cg, s_end, c_end)
            r2.append(np.where(on, (kn + sgn * s * rho) ** 2, np.nan))
        for s_psi, c_psi in ((s_end, c_end), (sg, cg)):   # the arc's ends
            px, py = kx + sgn * rho * c_psi, ky + sgn * rho * s_psi
            r2.append(px * px + py * py)
    wx, wy = t.B[0] - o2x, t.B[1] - o2y
    s_foot = -(wx * sg - wy * cg)
    fx, fy = wx + s_foot * sg, wy - s_foot * cg
    r2.append(np.where((s_foot >= 0.0) & (s_foot <= t.l2 - t.l1), fx * fx + fy * fy, np.nan))
    R2 = np.array(r2)
    return (np.minimum(np.sqrt(np.fmax.reduce(R2, axis=0)), hi) - np.maximum(np.sqrt(np.fmin.reduce(R2, axis=0)), lo))


def _gap_slope(t, kin, cb, sb, px, py, o2x, o2y, seg, kind, Kf, rt):
    """d gap / d phi1 at the active flank point (px, py) (relative to O2 in S1): at a stationary point or an
    end of the flank the point is held (envelope), at a crossing of the span's end it slides along the
    flank so that its radius stays there. theta clockwise from +y; w_perp = (w_y, -w_x) = d/dtheta of w."""
    x2, y2 = cb * px + sb * py, -sb * px + cb * py            # the point in S2
    sgn_, cgn = np.sin(kin.g), np.cos(kin.g)
    # r2 = Rot_beta r1 + T(phi1): d r2 = beta' (r2 - T)_perp + T'
    tx, ty = kin.rho * sgn_, kin.rho * cgn
    dx2 = kin.dbeta * (y2 - ty) + kin.drho * sgn_ + kin.rho * kin.dg * cgn
    dy2 = -kin.dbeta * (x2 - tx) + kin.drho * cgn - kin.rho * kin.dg * sgn_
    R2 = x2 * x2 + y2 * y2
    R = np.sqrt(R2)
    dR = (x2 * dx2 + y2 * dy2) / R
    dth = (y2 * dx2 - x2 * dy2) / R2
    # the flank's direction of increasing u, in S1, then S2
    ax, ay = px + o2x, py + o2y                                # the point in S1
    cx = np.where(seg == 0, t.O_a[0], t.O_f[0])
    cy = np.where(seg == 0, t.O_a[1], t.O_f[1])
    rho = np.where(seg == 0, t.rho_a, -t.rho_f)
    ux = np.where(seg == 1, t.sin_gamma, (ay - cy) / rho)
    uy = np.where(seg == 1, -t.cos_gamma, -(ax - cx) / rho)
    tx2, ty2 = cb * ux + sb * uy, -sb * ux + cb * uy
    R_u = (x2 * tx2 + y2 * ty2) / R
    th_u = (y2 * tx2 - x2 * ty2) / R2
    # theta_CS'(R) of the piece at R: theta = A + S arccos(z), z = (P R^2 + Q) / (W R)
    rows = np.arange(len(R))
    piece = (R < rt[:, 0]).astype(int) + (R < rt[:, 1])
    S, P, Q, W = take2(Kf, rows, 5 * piece + PIECE_FIELDS[1:])
    z = (P * R2 + Q) / (W * R)
    with np.errstate(invalid="ignore", divide="ignore"):
        dcs = -S * (P * R2 - Q) / (W * R2) / np.sqrt(1.0 - z * z)
        held = dcs * dR - dth
        sliding = -(dth - th_u * dR / R_u)
    return np.where(kind > 0, sliding, held)
