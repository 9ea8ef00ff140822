"""The objective vector of MODEL.md §8 and its exact Jacobian, for many designs at once.

    obj = hdopt.Objectives(cfg)
    ev = obj.evaluate(X)          # X: (n, v) = obj.variables (default rho_a [mm], rho_f [mm], gamma_deg [deg])
    ev.F, ev.G, ev.valid, ev.rule
    J = obj.jacobian(X)           # (n, k, v): dF / d(variables)

Values are those of `hdopt analyse` (the one engine, `engine.batch`). Derivatives come from the same
engine run with record=True and `derivatives.batch_grad` on it, for every variable (any continuous
config key: the chain rule through `config.design_partials`): the
implicit function theorem at the numeric solution with the model's partial derivatives from CasADi;
a minimum or maximum (over radii, poses, pairs) takes the derivative of its active element, so the
Jacobian is exact where the metric is smooth and one-sided at a switch of the active element.
`backend="casadi"` recomputes the values from the CasADi graphs instead (a cross-check).
An invalid design is `valid == False` with its rule; it never raises and its F, G are NaN.

Smooth variant (`optimise.smoothing_um` = tau > 0, or `Objectives(cfg, smoothing_um=tau)`), for
gradient-based refinement: backlash_max_um becomes the log-sum-exp maximum over the engaged pairs and
interference_margin_um the log-sum-exp minimum over the local least gaps beyond the contact basin's
walls (each refined local minimum and end of engagement there: `backlash.smooth_elements`), both with
temperature tau (um), so their gradients no longer jump where the active pair or local minimum
switches. They differ from `analyse`'s values by
at most tau ln(n) (n the pairs or local minima), on the conservative side. The other metrics are unchanged; 0 (the default) is the exact model.

Robust metrics (`least_gap_um@p1`, `interference_margin_um@p5`, ...: MODEL.md §11) are the metric at that
percentile of the config's tolerance model by first-order propagation, m + z_q sigma_lin with
sigma_lin = sqrt(sum (dm/dp_i sigma_i)^2), the exact derivatives in the toleranced keys taken with each
design's own CS held where it is (`sensitivities`). They have no Jacobian (it would take second
derivatives); `jacobian` says so.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from ..engine.analysis import analyse
from ..errors import ConfigError, InvalidDesign
from ..metrics import (
    DIFFERENTIABLE,
    EXACT_PROFILES,
    FULL_ONLY,
    METRIC,
    SUMMARY_METRICS,
    UM_PER_MM,
    UNDEFINED_RULES,
    flat_metrics,
    resolve,
    split_percentile,
)

CACHE_SIZE = 512                # ~100 kB an analysis


def sigma_linear(dm_dp, sigma) -> float:
    """The first-order standard deviation of a metric, sqrt(sum (dm/dp_i sigma_i)^2), from its derivatives
    dm_dp in the toleranced keys p_i and their sigma_i (MODEL.md §11)."""
    return float(np.sqrt(np.sum((np.asarray(dm_dp) * sigma) ** 2)))


def _z_score(name: str) -> float | None:
    """The standard normal quantile of a metric's percentile (`least_gap_um@p1` -> -2.326), None without."""
    q = split_percentile(name)[1]
    return None if q is None else NormalDist().inv_cdf(q / 100.0)


@dataclass(frozen=True)
class Evaluation:
    F: np.ndarray            # (n, k) objective values, in the metrics' units
    G: np.ndarray            # (n, c) constraints, <= 0 feasible
    valid: np.ndarray        # (n,) bool
    rule: list               # (n,) None, or the rule that makes the design invalid


class Objectives:
    """The objectives named in cfg.optimise (default MODEL.md §8) over the design variables of
    cfg.optimise.variables (default rho_a [mm], rho_f [mm], gamma_deg [deg]; any continuous config key)."""

    def __init__(self, cfg, smoothing_um: float | None = None):
        from ..config import Config, load_config

        self.cfg = cfg if isinstance(cfg, Config) else load_config(cfg)
        self.smoothing_um = float(self.cfg.optimise.smoothing_um if smoothing_um is None else smoothing_um)
        if not (math.isfinite(self.smoothing_um) and self.smoothing_um >= 0.0):
            raise ConfigError("optimise.smoothing_um", smoothing_um, "must be a finite temperature >= 0 (um)")
        if self.cfg.flexspline.construction != "standard":
            raise ConfigError("flexspline.construction", self.cfg.flexspline.construction,
                              "optimising over rho_a, rho_f, gamma_deg needs the standard construction")
        self.base = self.cfg.design()
        self.numerics = self.cfg.numerics()
        self._sections = self.cfg.sections()
        var = self.cfg.variables()
        self.variables = list(var)                     # their names: X's columns
        self._var_keys = [key for key, _ in var.values()]
        self.bounds = [list(b) for _, b in var.values()]
        prof = self.cfg.analysis.cs_profile
        self.names = list(self.cfg.optimise.objectives)
        self._keys = [resolve(n, prof) for n in self.names]
        self.senses = [k[2] for k in self._keys]
        self.constraint_names = list(self.cfg.optimise.constraints)
        self._bounds = [(resolve(n, prof), v) for n, v in self.cfg.optimise.constraints.items()]
        # robust metrics (`x@p5`): the percentile of the tolerance model by first-order propagation
        self._z = [_z_score(n) for n in self.names]
        self._bz = [_z_score(n) for n in self.constraint_names]
        self.robust = any(z is not None for z in self._z + self._bz)
        tol = self.cfg.tolerances()
        self._tol_keys = [key for key, _ in tol.values()]
        self._tol_sigma = np.array([s for _, s in tol.values()], dtype=float)
        # the CS profiles the objectives and constraints read: the only ones analysed and differentiated
        self._profiles = tuple(sorted({p for _, p, _ in self._keys if p} | {p for (_, p, _), _ in self._bounds if p}))
        self._model = None
        self._cache: OrderedDict = OrderedDict()   # the latest analyses (evaluate with backend="analyse")
        self.last_errors: dict = {}                # designs of the last batched call the engine failed on, why

    def __getstate__(self):
        # what a worker needs is the config; the CasADi graphs and the cache are rebuilt there
        return {"cfg": self.cfg, "smoothing_um": self.smoothing_um}

    def __setstate__(self, state):
        self.__init__(state["cfg"], state["smoothing_um"])

    # -- values ---------------------------------------------------------------------------------------
    def design(self, x):
        """The Design of the variables' values x (in their config units: mm, deg, coefficients)."""
        from ..config import design_from

        return design_from(self._sections, dict(zip(self._var_keys, (float(v) for v in x))))

    _design = design

    def _analyse(self, x):
        """(analysis, None) or (None, rule); never raises for a bad design. The latest CACHE_SIZE results
        are kept, so that designs evaluated with backend="analyse" again are not analysed again."""
        key = tuple(float(v) for v in x)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        out = self._analyse_uncached(x)
        self._cache[key] = out
        while len(self._cache) > CACHE_SIZE:
            self._cache.popitem(last=False)
        return out

    def _analyse_uncached(self, x):
        if not np.all(np.isfinite(x)):
            return None, "not_finite"
        try:
            a = analyse(self._design(x), self.numerics, profiles=self._profiles)
        except InvalidDesign as exc:
            return None, exc.rule
        if "fitted" in self._profiles and a.fitted_cs is None:
            return None, a.fitted_error.rule if a.fitted_error else "fitted_missing"
        if "given" in self._profiles and a.given_cs is None:
            return None, a.given_error.rule if a.given_error else "given_missing"
        return a, None

    @staticmethod
    def _value(flat: dict, key) -> float:
        name, prof, _ = key
        return flat[f"{prof}_{name}" if prof else name]

    def evaluate(self, X, backend: str = "numpy") -> Evaluation:
        """F, G, valid, rule of the designs X (n, 3). backend "numpy": the engine on all designs at once
        (`engine.batch`); "analyse": `analyse` design by design (the same engine, a batch of one each);
        "casadi": the values recomputed from the CasADi graphs."""
        if backend not in ("numpy", "analyse", "casadi"):
            raise ConfigError("backend", backend, "must be numpy, analyse or casadi")
        if backend == "numpy":
            return self._evaluate_batched(X)
        if backend == "casadi":
            return self._evaluate_casadi(X)
        return self._evaluate_each(X)

    def _designs(self, X) -> list:
        return [self._design(x) if np.all(np.isfinite(x)) else None for x in X]

    def _engine(self, record: bool = False) -> dict:
        """The options of `engine.batch.drive` these objectives need."""
        names = {name for name, _, _ in self._keys} | {name for (name, _, _), _ in self._bounds}
        return {"profiles": self._profiles, "full": bool(names & FULL_ONLY), "record": record,
                "smoothing": self.smoothing_um / UM_PER_MM,
                "require_fitted": bool(set(self._profiles) & set(EXACT_PROFILES))}

    def _evaluate_batched(self, X, chunk: int | None = None) -> Evaluation:
        """evaluate through the engine (`engine.batch`), many designs at once."""
        from ..engine.batch import CHUNK, drive

        X = np.atleast_2d(np.asarray(X, dtype=float))
        n, k, c = len(X), len(self.names), len(self._bounds)
        F, G = np.full((n, k), np.nan), np.full((n, c), np.nan)
        valid, rule = np.zeros(n, dtype=bool), [None] * n
        if self.robust:                  # the values with the derivatives that propagate the tolerances
            return self._evaluate_recorded(X, numpy_values=True, chunk=chunk)
        self.last_errors = drive(self.numerics, self._designs(X), chunk or CHUNK, rule,
                                 lambda b, res: res,
                                 lambda i, j, res: self._put_row(i, lambda key: res[key[:2]][j], F, G, valid, rule),
                                 **self._engine())
        return Evaluation(F, G, valid, rule)

    def _evaluate_each(self, X) -> Evaluation:
        """evaluate, one `analyse` per design (cached for the jacobian); with robust metrics, each design a
        batch of one of the engine."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if self.robust:
            parts = [self._evaluate_batched(x[None, :]) for x in X]
            return Evaluation(np.concatenate([p.F for p in parts]).reshape(len(X), len(self.names)),
                              np.concatenate([p.G for p in parts]).reshape(len(X), len(self._bounds)),
                              np.concatenate([p.valid for p in parts]).astype(bool), [r for p in parts for r in p.rule])
        n, k, c = len(X), len(self.names), len(self._bounds)
        F, G = np.full((n, k), np.nan), np.full((n, c), np.nan)
        valid, rule = np.zeros(n, dtype=bool), [None] * n
        for i, x in enumerate(X):
            a, why = self._analyse(x)
            if a is None:
                rule[i] = why
                continue
            flat = self._numpy_values(a)
            self._put_row(i, lambda key: self._value(flat, key), F, G, valid, rule)
        return Evaluation(F, G, valid, rule)

    def _put_row(self, i, value, F, G, valid, rule, spread=None) -> None:
        """Row i of F and G from value(metric key), valid; or rule "metric_undefined" if one is not finite.
        spread(metric key): its sigma_lin, for the robust metrics (value + z sigma_lin)."""
        def at(key, z):
            return value(key) if z is None else value(key) + z * spread(key)

        f = np.array([at(key, z) for key, z in zip(self._keys, self._z)])
        g = np.array([self._constraint(at(key, z), bound, key[2]) for (key, bound), z in zip(self._bounds, self._bz)])
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(g))):
            undefined = [key[0] for key, v in zip(self._keys + [key for key, _ in self._bounds], np.r_[f, g])
                         if not np.isfinite(v)]
            rule[i] = next((UNDEFINED_RULES[n] for n in undefined if n in UNDEFINED_RULES), "metric_undefined")
            return
        F[i], G[i], valid[i] = f, g, True

    def _numpy_values(self, a) -> dict:
        """flat_metrics, with the smooth variants of backlash_max and the margin where smoothing is on."""
        flat = flat_metrics(a)
        if self.smoothing_um > 0.0:
            from ..engine.backlash import smooth_metrics

            for prof in self._profiles:
                sm = smooth_metrics(a.backlash[prof], self.smoothing_um / UM_PER_MM)
                for short, v in sm.items():
                    name = SUMMARY_METRICS[short]
                    flat[f"{prof}_{name}"] = v * METRIC[name].scale
        return flat

    @staticmethod
    def _constraint(value, bound, sense):
        return bound - value if sense == "max" else value - bound

    # -- derivatives ------------------------------------------------------------------------------------
    @property
    def model(self):
        """The CasADi graphs of the derivatives, with p = rho_a, rho_f, gamma and the other Design fields
        that the variables move (`SymbolicModel.fields`)."""
        if self._model is None:
            from ..config import design_partials
            from ..derivatives.symbolic import EXTRA_FIELDS, SymbolicModel

            moved = design_partials(self._sections, self._var_keys + self._tol_keys)
            self._model = SymbolicModel(self.base, tuple(f for f in EXTRA_FIELDS if f in moved))
        return self._model

    def jacobian(self, X, backend: str = "batch") -> np.ndarray:
        """(n, k, v): dF/d(variables) in their config units (rho_a [mm], rho_f [mm], gamma_deg [deg], and any
        other continuous key's: a coefficient, mm); NaN rows for invalid designs.
        backend "batch": all designs at once (`derivatives.batch_grad`); "analyse": each design a batch of
        one (the same derivatives: no design's depend on the others in its batch)."""
        return self._jacobian(X, self._keys, [1.0] * len(self._keys), backend)

    def constraint_jacobian(self, X, backend: str = "batch") -> np.ndarray:
        """(n, c, v): dG/d(variables) (G = bound - metric for 'max' metrics, metric - bound for 'min')."""
        keys = [key for key, _ in self._bounds]
        return self._jacobian(X, keys, [-1.0 if key[2] == "max" else 1.0 for key in keys], backend)

    def _jacobian(self, X, keys, signs, backend: str = "batch") -> np.ndarray:
        if self.robust:
            raise ConfigError("optimise.objectives", [n for n, z in zip(self.names + self.constraint_names,
                                                                        self._z + self._bz) if z is not None],
                              "a percentile (x@pN) has no exact derivative in hdopt: its sigma_lin is made of first "
                              "derivatives, so its gradient needs second ones; refine plain metrics only")
        for (name, _, _) in keys:
            if name not in DIFFERENTIABLE:
                raise ConfigError("optimise.objectives", name, "has no exact derivative in hdopt (yet)")
        if backend not in ("batch", "analyse"):
            raise ConfigError("backend", backend, "must be batch or analyse")
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if backend == "batch":
            J = self._jacobian_batched(X, keys)                        # (n, k, len(fields))
        else:                                                           # each design a batch of one
            J = np.concatenate([self._jacobian_batched(x[None, :], keys) for x in X]) if len(X) else \
                np.zeros((0, len(keys), self.model.n))
        D = np.stack([self._field_rates(x, self._var_keys) for x in X]) if len(X) else \
            np.zeros((0, self.model.n, len(self.variables)))
        return np.einsum("nkf,nfv->nkv", J, D) * np.asarray(signs, dtype=float)[None, :, None]

    def _field_rates(self, x, keys) -> np.ndarray:
        """d field / d key (len(fields), len(keys)) at the design of variables x (w0 = w0* m (Zc - Zf) / 2
        moves with both where both vary); zeros where x is not finite."""
        from ..config import design_partials

        fields = self.model.fields
        D = np.zeros((len(fields), len(keys)))
        if np.all(np.isfinite(x)):
            values = dict(zip(self._var_keys, (float(v) for v in x)))
            for f, rates in design_partials(self._sections, keys, values).items():
                D[fields.index(f)] = rates
        return D

    def sensitivities(self, X, keys, fixed_cs: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The objectives' plain metrics (n, k) and their exact d/d(keys) (n, k, len(keys)) in the keys'
        config units, with the CS held where it is (fixed_cs: MODEL.md §11's sensitivities; only a CS flank
        offset moves it). keys: any continuous config keys of the tolerance model or the variables."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        V = np.full((len(X), len(self._keys)), np.nan)
        J = np.full((len(X), len(self._keys), len(keys)), np.nan)

        def put(i, j, out):
            res, m = out
            D = self._field_rates(X[i], keys)
            for q, key in enumerate(self._keys):
                V[i, q] = res[key[:2]][j]
                J[i, q] = m[key[:2]][1][j] @ D

        self._recorded(X, put, fixed_cs=fixed_cs, with_values=True, keys=[key[:2] for key in self._keys])
        return V, J

    def spread(self, grad, rates) -> float:
        """`sigma_linear` over the tolerance model's keys p_i of a metric whose d/d(model fields) is grad, at a
        design whose d field / d p_i are rates (`_field_rates`)."""
        return sigma_linear(grad @ rates, self._tol_sigma)

    def differentiable_variables(self) -> bool:
        """Whether every objective and constraint has exact derivatives (in every variable)."""
        keys = self._keys + [key for key, _ in self._bounds]
        return not self.robust and all(name in DIFFERENTIABLE for name, _, _ in keys)

    def _recorded(self, X, put, rule=None, fixed_cs: bool = False, with_values: bool = False,
                  chunk: int | None = None, keys=None) -> None:
        """The engine on designs X with record=True and `derivatives.batch_grad` on each chunk: put(i, j,
        metrics) of design i (the chunk's j-th), {(name, profile): (values, d/dp)} of its chunk (fixed_cs:
        with the CS held, `BatchGradients`; with_values: put(i, j, (engine results, metrics)); keys: the
        (name, profile) pairs needed, default all)."""
        from ..derivatives.batch_grad import BatchGradients
        from ..engine.batch import CHUNK, drive

        def prepare(b, res):
            grads = BatchGradients(b, self.model, fixed_cs=fixed_cs).metrics(keys)
            return (res, grads) if with_values else grads

        self.last_errors = drive(self.numerics, self._designs(X), chunk or CHUNK,
                                 [None] * len(X) if rule is None else rule, prepare, put, **self._engine(record=True))

    def _jacobian_batched(self, X, keys) -> np.ndarray:
        """(n, len(keys), np) d metric/dp (p: `SymbolicModel.fields`, mm and rad), many designs at once."""
        J = np.full((len(X), len(keys), self.model.n), np.nan)

        def put(i, j, grads):
            for q, (name, prof, _) in enumerate(keys):
                J[i, q] = grads[(name, prof)][1][j]

        self._recorded(X, put)
        return J

    def _evaluate_casadi(self, X) -> Evaluation:
        """evaluate with the values of the CasADi graphs (`derivatives.batch_grad`): the second backend."""
        return self._evaluate_recorded(X, numpy_values=False)

    def _evaluate_recorded(self, X, numpy_values: bool, chunk: int | None = None) -> Evaluation:
        """evaluate through a recorded engine run: the values of the engine (numpy_values) or of the CasADi
        graphs, and the robust metrics' sigma_lin from the exact derivatives with the CS held where it is
        (each design's own CS: MODEL.md §11)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n, k, c = len(X), len(self.names), len(self._bounds)
        F, G = np.full((n, k), np.nan), np.full((n, c), np.nan)
        valid, rule = np.zeros(n, dtype=bool), [None] * n

        def put(i, j, out):
            res, m = out
            value = (lambda key: res[key[:2]][j]) if numpy_values else (lambda key: m[key[:2]][0][j])
            rates = self._field_rates(X[i], self._tol_keys) if self.robust else None     # once a design
            self._put_row(i, value, F, G, valid, rule, lambda key: self.spread(m[key[:2]][1][j], rates))

        pairs = list(zip(self._keys, self._z)) + [(key, z) for (key, _), z in zip(self._bounds, self._bz)]
        keys = [key[:2] for key, z in pairs if z is not None or not numpy_values]
        self._recorded(X, put, rule, fixed_cs=True, with_values=True, chunk=chunk, keys=keys)
        return Evaluation(F, G, valid, rule)
