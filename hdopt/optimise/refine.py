"""Gradient refinement of a Pareto front: ε-constraint problems solved by IPOPT with the exact Jacobian.

    from hdopt.optimise.refine import RefineSettings, refine_front
    res = refine_front(obj, X_front, F_front, bounds, RefineSettings(points=3, seed=1, max_iter=30))
    res.X, res.F, res.G            # (p, v), (p, k), (p, c): the final point of each solve
    res.added                      # (p,) bool: joined the front (dominates its start or is non-dominated)
    res.kkt                        # (p,) first-order optimality residual at the final point (see below)
    res.hv_before, res.hv_after    # hypervolume of the front before and after, normalised (see below)
    res.front_X, res.front_F       # the non-dominated union of the front and the added points

`hdopt optimise` calls this when `optimise.refine.points > 0`; it is usable on any front.

Method. `points` rows of the front are chosen by farthest-point sampling in the normalised objective
space (the first row drawn with `seed`, so the choice is deterministic). From each start x0 one
objective i is improved (`objective="room"`: the one in which x0 lies farthest from the front's ideal,
normalised; `"cycle"`: i = point number mod k; or a fixed index) in the ε-constraint problem

    min  s_i f_i(x) / r_i    s.t.  s_j f_j(x) <= s_j f_j(x0)  (j != i),   G(x) <= 0,   lo <= x <= hi

with s = +1 for 'min' and -1 for 'max' objectives and r the front's range per objective. IPOPT (CasADi
`nlpsol`, limited-memory Hessian, at most `max_iter` iterations) works in variables scaled to the unit
box; the model is a `casadi.Callback` over `Objectives.evaluate`, whose Jacobian is a second Callback over
`Objectives.jacobian` (and `constraint_jacobian`, unless each constraint is also an objective, when its
row is the objective's row with the constraint's sign). The last few evaluations are cached, since IPOPT
asks for values and derivatives at the same point through several functions. An invalid design
evaluates to NaN, which IPOPT treats as an evaluation error and backtracks from. A start that is itself
invalid is not solved; a solve that raises, or ends at an invalid or infeasible design, keeps its start
point (`status` says why, `kkt` is NaN).

Acceptance. A final point is `added` when it is feasible (G <= 0) and either dominates its start point
or is not weakly dominated by any point of the front; otherwise it is dropped from `front_X, front_F`.
The objectives are minima and maxima over poses (piecewise smooth), so solves often stop at a kink or at
`max_iter`; the IPOPT status of each is reported, not hidden.

KKT residual. At the final point, in the scaled problem above, with the derivatives there and the
best multipliers for the constraints active there (lam >= 0 by non-negative least squares, `scipy.optimize.nnls`,
on the ε- and design constraints within ACTIVE_TOL of their bound and the bounds u = 0 or 1 met),

    kkt = min_{lam >= 0} || ∇f + Σ_active lam_j ∇g_j ||_2 / (1 + ||∇f||_2),

f the scaled objective, g the scaled constraints (ε rows divided by r_j, G rows by the front's range of
the same metric when it is an objective, else unscaled; a bound's gradient is -e_i at 0, +e_i at 1).
It is a measure of the point itself, not of IPOPT's multipliers, which mean nothing where a solve stopped
at its iteration limit: 0 at a first-order (KKT) point, ~1 where the objective could still be improved
along a feasible direction. Primal feasibility is reported through G.

Hypervolume. Objectives are converted to minimisation ('max' negated) and each is mapped affinely so
that the front's ideal (best value) goes to 0 and the reference point to 1; `pymoo.indicators.hv.HV`
with reference (1, ..., 1) then gives the dominated fraction of the box [ideal, ref] (points beyond the
ideal may push it above 1). The reference point defaults to the front's worst value plus 10 % of its
range per objective; pass `ref_point` (in the objectives' own units and senses, like F) to compare runs.
`res.ref_point` is the one used, in the same units. Rows of F_front that are not finite are ignored for
the sampling's normalisation and the hypervolume.
"""
from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .front import nondominated

DEFAULT_MARGIN = 0.1            # reference point: worst + margin * range, per objective
ACTIVE_TOL = 1e-5               # a scaled constraint this close to its bound is active (KKT residual)
_CACHE_SIZE = 8


@dataclass(frozen=True)
class RefineResult:
    X: np.ndarray               # (p, v) final point of each solve (the start where the solve failed)
    F: np.ndarray               # (p, k) its objectives, metric units and senses of objectives.senses
    G: np.ndarray               # (p, c) its constraints, <= 0 feasible
    kkt: np.ndarray             # (p,) stationarity residual (module docstring); NaN where no solve ended
    hv_before: float            # normalised hypervolume of F_front
    hv_after: float             # normalised hypervolume of front_F
    added: np.ndarray           # (p,) bool
    ref_point: np.ndarray       # (k,) reference point used, metric units and senses
    front_X: np.ndarray         # (q, v) non-dominated union of the front and the added points
    front_F: np.ndarray         # (q, k)
    start: np.ndarray           # (p,) row of X_front each solve started from
    objective: np.ndarray       # (p,) index of the objective improved
    status: list                # (p,) IPOPT return status, or why no solve ran / its result was kept out
    seconds: np.ndarray         # (p,) wall time per solve
    evaluations: np.ndarray     # (p, 2) model evaluations and Jacobians (cache misses) per solve


# -- the model as a cached numeric black box --------------------------------------------------------------
class _Model:
    """y(x) = [F; G] and dy/dx, cached on x; NaN where the design is invalid."""

    def __init__(self, objectives, v: int):
        self.obj, self.v = objectives, v
        self.k, self.c = len(objectives.names), len(objectives.constraint_names)
        # a constraint on a metric that is also an objective: its derivative is that objective's row
        self._g_from_f = []
        for name in objectives.constraint_names:
            if name not in objectives.names:
                self._g_from_f = None
                break
            i = objectives.names.index(name)
            self._g_from_f.append((i, -1.0 if objectives.senses[i] == "max" else 1.0))
        self._values: OrderedDict = OrderedDict()
        self._jacobians: OrderedDict = OrderedDict()
        self.n_eval = self.n_jac = 0
        self.budget = None          # model evaluations left in the current solve (None: no limit)

    @staticmethod
    def _remember(cache, key, value):
        cache[key] = value
        if len(cache) > _CACHE_SIZE:
            cache.popitem(last=False)

    def values(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float).ravel()
        key = x.tobytes()
        if key not in self._values:
            if self.budget is not None:
                if self.budget <= 0:
                    return np.full(self.k + self.c, np.nan)     # spent: IPOPT sees an evaluation error
                self.budget -= 1
            self.n_eval += 1
            ev = self.obj.evaluate(x[None, :])
            y = np.concatenate([ev.F[0], ev.G[0]]) if ev.valid[0] else np.full(self.k + self.c, np.nan)
            self._remember(self._values, key, y)
        return self._values[key]

    def jacobian(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float).ravel()
        key = x.tobytes()
        if key not in self._jacobians:
            self.n_jac += 1
            jf = self.obj.jacobian(x[None, :])[0]
            if self.c == 0:
                jg = np.zeros((0, len(x)))
            elif self._g_from_f is not None:
                jg = np.array([sign * jf[i] for i, sign in self._g_from_f])
            else:
                jg = self.obj.constraint_jacobian(x[None, :])[0]
            self._remember(self._jacobians, key, np.vstack([jf, jg]))
        return self._jacobians[key]


def _callback(model: _Model, name: str):
    """casadi Function x (v) -> [F; G] with an exact Jacobian (itself a Callback); keep it referenced."""
    import casadi

    n, v = model.k + model.c, model.v

    class Jacobian(casadi.Callback):
        def __init__(self, name, opts):
            casadi.Callback.__init__(self)
            self.construct(name, opts)

        def get_n_in(self):
            return 2                                     # nominal input, nominal output (unused)

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return casadi.Sparsity.dense(v, 1) if i == 0 else casadi.Sparsity(n, 1)

        def get_sparsity_out(self, i):
            return casadi.Sparsity.dense(n, v)

        def eval(self, arg):
            return [casadi.DM(model.jacobian(np.array(arg[0]).ravel()))]

    class Values(casadi.Callback):
        def __init__(self, name):
            casadi.Callback.__init__(self)
            self.construct(name, {})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return casadi.Sparsity.dense(v, 1)

        def get_sparsity_out(self, i):
            return casadi.Sparsity.dense(n, 1)

        def eval(self, arg):
            return [casadi.DM(model.values(np.array(arg[0]).ravel()))]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self._jacobian = Jacobian(name, opts)        # casadi holds no reference of its own
            return self._jacobian

    return Values(name)


# -- front bookkeeping --------------------------------------------------------------------------------------
def _to_min(F, senses) -> np.ndarray:
    return np.asarray(F, dtype=float) * np.array([-1.0 if s == "max" else 1.0 for s in senses])


def _dominates(a, b) -> bool:
    """a dominates b (minimisation)."""
    return bool(np.all(a <= b) and np.any(a < b))


def _weakly_dominated(f, front) -> bool:
    return bool(len(front) and np.any(np.all(front <= f, axis=1)))


def _farthest_points(Z, points: int, seed: int) -> list[int]:
    """points row indices of Z (m, k), greedy farthest-point order from a seeded first row."""
    m = len(Z)
    points = min(points, m)
    if points <= 0:
        return []
    chosen = [int(np.random.default_rng(seed).integers(m))]
    d = np.linalg.norm(Z - Z[chosen[0]], axis=1)
    while len(chosen) < points:
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, np.linalg.norm(Z - Z[j], axis=1))
    return chosen


def _hypervolume(Fm, ideal, ref) -> float:
    from pymoo.indicators.hv import HV

    Fm = Fm[np.all(np.isfinite(Fm), axis=1)]
    if len(Fm) == 0:
        return 0.0
    return float(HV(ref_point=np.ones(len(ideal)))((Fm - ideal) / (ref - ideal)))


# -- one ε-constraint solve -------------------------------------------------------------------------------------
def _solve(model, x0, i, senses, scale, bounds, max_iter, max_evaluations, tol):
    """(x, y, kkt, status, solved) of one ε-constraint solve from x0 improving objective i."""
    import casadi

    k, c = model.k, model.c
    lo, hi = np.array([b[0] for b in bounds], float), np.array([b[1] for b in bounds], float)
    span = hi - lo
    y0 = model.values(x0)
    if not np.all(np.isfinite(y0)):
        return x0, y0, np.nan, "invalid_start", False
    s = np.array([-1.0 if v == "max" else 1.0 for v in senses])
    others = [j for j in range(k) if j != i]
    # scaled objective and constraints as affine maps of y = [F; G]: f = a_f . y,  g = A_g y - b_g <= 0
    a_f = np.zeros(k + c)
    a_f[i] = s[i] / scale[i]
    A_g = np.zeros((len(others) + c, k + c))
    for r, j in enumerate(others):
        A_g[r, j] = s[j] / scale[j]
    for r in range(c):
        A_g[len(others) + r, k + r] = 1.0 / scale[k + r]
    b_g = A_g @ np.concatenate([y0[:k], np.zeros(c)])       # ε rows at f_j(x0); G rows at 0

    cb = _callback(model, f"hdopt_refine_model_{i}")
    u = casadi.MX.sym("u", len(lo))
    y = cb(casadi.DM(lo) + casadi.DM(span) * u)
    nlp = {"x": u, "f": casadi.mtimes(casadi.DM(a_f).T, y), "g": casadi.mtimes(casadi.DM(A_g), y)}
    opts = {"print_time": False, "show_eval_warnings": False,
            "ipopt": {"hessian_approximation": "limited-memory", "print_level": 0, "sb": "yes",
                      "max_iter": int(max_iter), "tol": tol, "acceptable_tol": 10 * tol,
                      "acceptable_iter": 3}}
    solver = casadi.nlpsol("hdopt_refine", "ipopt", nlp, opts)
    ubg = b_g - 1e-6        # a back-off of 1e-6 of the front's range: ε rows end below f_j(x0), G below 0
    u0 = np.clip((np.asarray(x0, float) - lo) / span, 0.0, 1.0)
    model.budget = max_evaluations
    try:
        sol = solver(x0=u0, lbx=0.0, ubx=1.0, lbg=-np.inf, ubg=ubg)
    except RuntimeError as exc:                                # an exception inside a callback
        return x0, y0, np.nan, f"error: {exc}".splitlines()[0], False
    finally:
        spent, model.budget = model.budget is not None and model.budget <= 0, None
    status = solver.stats().get("return_status", "unknown") + (" (evaluation budget spent)" if spent else "")
    u_opt = np.clip(np.array(sol["x"]).ravel(), 0.0, 1.0)
    x = lo + span * u_opt
    y = model.values(x)
    if not np.all(np.isfinite(y)):
        return x0, y0, np.nan, f"{status} (invalid result, kept start)", False
    if c and np.any(y[k:] > 0.0):
        return x0, y0, np.nan, f"{status} (infeasible result, kept start)", False
    J = model.jacobian(x) * span                              # dy/du
    kkt = kkt_residual(a_f @ J, A_g @ J, A_g @ y - ubg, u_opt)
    return x, y, kkt, status, True


def kkt_residual(grad_f, grad_g, g, u, active_tol: float = ACTIVE_TOL) -> float:
    """min over lam >= 0 of |grad_f + sum lam_j grad_j| / (1 + |grad_f|), over the constraints g <= 0
    (rows of grad_g) with g >= -active_tol and the unit box's bounds u = 0, 1 met (module docstring)."""
    from scipy.optimize import nnls

    cols = [grad_g[j] for j in np.flatnonzero(np.asarray(g) >= -active_tol)]
    eye = np.eye(len(u))
    cols += [-eye[i] for i in np.flatnonzero(u <= 0.0)] + [eye[i] for i in np.flatnonzero(u >= 1.0)]
    if cols:
        _, res = nnls(np.array(cols).T, -np.asarray(grad_f, float))
    else:
        res = float(np.linalg.norm(grad_f))
    return float(res / (1.0 + np.linalg.norm(grad_f)))


# -- the front ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RefineSettings:
    """How `refine_front` refines a front (module docstring); every field has a default."""
    points: int = 1                  # rows of the front to refine (farthest-point choice, unless start)
    seed: int = 1                    # the farthest-point choice's first row
    max_iter: int = 30               # IPOPT iterations per solve
    ref_point: object = None         # (k,) for the hypervolume, units and senses of F (None: worst + 10 %)
    objective: object = "room"       # "room", "cycle" or an objective's index
    start: object = None             # rows of the front to refine, instead of the farthest-point choice
    tol: float = 1e-6                # IPOPT tol (acceptable_tol 10 tol)
    max_evaluations: int | None = None   # model evaluations per solve (None: 4 max_iter + 10)


@dataclass(frozen=True)
class _FrontScale:
    """The front in minimisation form with its normalisation (ideal, range) and the reference point."""
    Fm: np.ndarray              # (m, k) F_front, 'max' objectives negated
    finite: np.ndarray          # (m,) bool: rows with every objective finite
    ideal: np.ndarray           # (k,)
    rng: np.ndarray             # (k,) range per objective (a flat one still scales)
    ref_m: np.ndarray           # (k,) reference point, minimisation form

    @property
    def Z(self) -> np.ndarray:
        return (self.Fm - self.ideal) / self.rng


def _check_front(X_front, F_front, bounds, k: int) -> None:
    nv = len(bounds)
    if X_front.shape[1] != nv or F_front.shape != (len(X_front), k):
        raise ValueError(f"X_front must be (m, {nv}) and F_front (m, {k}); got {X_front.shape}, {F_front.shape}")
    if any(not lo < hi for lo, hi in bounds):
        raise ValueError(f"bounds must be (lo, hi) with lo < hi; got {bounds}")


def _front_scale(F_front, senses, ref_point) -> _FrontScale:
    Fm = _to_min(F_front, senses)
    finite = np.all(np.isfinite(Fm), axis=1)
    if not finite.any():
        raise ValueError("F_front has no finite row")
    ideal, worst = Fm[finite].min(axis=0), Fm[finite].max(axis=0)
    rng = worst - ideal
    rng = np.where(rng > 0, rng, np.maximum(np.abs(ideal), 1.0) * 1e-3)   # a flat objective still scales
    if ref_point is None:
        ref_m = worst + DEFAULT_MARGIN * rng
    else:
        ref_m = _to_min(np.asarray(ref_point, dtype=float).reshape(1, len(senses)), senses)[0]
        if np.any(ref_m <= ideal):
            raise ValueError("ref_point must be worse than the front's best value in every objective")
    return _FrontScale(Fm=Fm, finite=finite, ideal=ideal, rng=rng, ref_m=ref_m)


def _start_rows(fs: _FrontScale, settings: RefineSettings) -> np.ndarray:
    start = settings.start
    if start is None:
        order = np.flatnonzero(fs.finite)
        start = order[_farthest_points(fs.Z[fs.finite], settings.points, settings.seed)]
    return np.asarray(start, dtype=int)


def _objective_index(objective, z, n: int, k: int) -> int:
    """The objective improved from a start: "room" (farthest from the ideal), "cycle" or a fixed index."""
    if objective == "room":
        z = z if np.all(np.isfinite(z)) else np.zeros(k)
        return int(np.argmax(z))
    if objective == "cycle":
        return n % k
    return int(objective)


def _solve_starts(model, X_front, fs: _FrontScale, start, senses, scale, bounds, settings: RefineSettings) -> dict:
    """One ε-constraint solve from each start row: the arrays of RefineResult (without the front's)."""
    k, c, nv, p = model.k, model.c, len(bounds), len(start)
    max_evaluations = settings.max_evaluations
    if max_evaluations is None:
        max_evaluations = 4 * settings.max_iter + 10
    X, F, G = np.full((p, nv), np.nan), np.full((p, k), np.nan), np.full((p, c), np.nan)
    kkt, added, seconds = np.full(p, np.nan), np.zeros(p, dtype=bool), np.zeros(p)
    which, status, counts = np.zeros(p, dtype=int), [], np.zeros((p, 2), dtype=int)
    front_m, Z = fs.Fm[fs.finite], fs.Z
    for n, row in enumerate(start):
        i = _objective_index(settings.objective, Z[row], n, k)
        e0, j0, t0 = model.n_eval, model.n_jac, time.perf_counter()
        x, y, kkt[n], st, solved = _solve(model, X_front[row], i, senses, scale, bounds, settings.max_iter,
                                          max_evaluations, settings.tol)
        seconds[n] = time.perf_counter() - t0
        counts[n] = (model.n_eval - e0, model.n_jac - j0)
        X[n], F[n], G[n], which[n] = x, y[:k], y[k:], i
        status.append(st)
        if not solved:
            continue                                           # no solve, or its start was kept
        f = _to_min(F[n][None, :], senses)[0]
        added[n] = _dominates(f, fs.Fm[row]) if fs.finite[row] else False
        added[n] = added[n] or not _weakly_dominated(f, front_m)
    return {"X": X, "F": F, "G": G, "kkt": kkt, "added": added, "objective": which, "status": status,
            "seconds": seconds, "evaluations": counts}


def refine_front(objectives, X_front, F_front, bounds, settings: RefineSettings = RefineSettings()) -> RefineResult:
    """Refine `settings.points` rows of a front by ε-constraint IPOPT solves (module docstring).

    objectives: hdopt.Objectives (or anything with names, senses, constraint_names, evaluate, jacobian,
    constraint_jacobian). X_front (m, v) in the variables' units (default rho_a [mm], rho_f [mm], gamma_deg [deg]); F_front (m, k) in the
    objectives' units and senses. bounds: ((lo, hi),) * v in the same units. settings: RefineSettings
    (points, seed, max_iter, ref_point, objective, start, tol, max_evaluations; see its fields).
    max_evaluations bounds IPOPT's backtracking at the edge of the valid designs, where each cut-back is a
    full evaluation.
    """
    X_front = np.atleast_2d(np.asarray(X_front, dtype=float))
    F_front = np.atleast_2d(np.asarray(F_front, dtype=float))
    senses = list(objectives.senses)
    k = len(senses)
    _check_front(X_front, F_front, bounds, k)
    fs = _front_scale(F_front, senses, settings.ref_point)
    hv_before = _hypervolume(fs.Fm[fs.finite], fs.ideal, fs.ref_m)
    start = _start_rows(fs, settings)

    # constraint scale: the front's range of the same metric when it is an objective
    g_scale = np.array([fs.rng[objectives.names.index(n)] if n in objectives.names else 1.0
                        for n in objectives.constraint_names])
    scale = np.concatenate([fs.rng, g_scale])
    r = _solve_starts(_Model(objectives, len(bounds)), X_front, fs, start, senses, scale, bounds, settings)

    added = r["added"]
    union_X = np.vstack([X_front[fs.finite], r["X"][added]])
    union_m = np.vstack([fs.Fm[fs.finite], _to_min(r["F"][added], senses)])
    keep = nondominated(union_m)
    front_X, front_F = union_X[keep], _to_min(union_m[keep], senses)   # negating twice restores the senses
    hv_after = _hypervolume(union_m[keep], fs.ideal, fs.ref_m)
    return RefineResult(hv_before=hv_before, hv_after=hv_after, ref_point=_to_min(fs.ref_m[None, :], senses)[0],
                        front_X=front_X, front_F=front_F, start=start, **r)
