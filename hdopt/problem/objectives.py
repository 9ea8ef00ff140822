"""The objective vector of MODEL.md §8 and its exact Jacobian, for many designs at once.

    obj = hdopt.Objectives(cfg)
    ev = obj.evaluate(X)          # X: (n, v) = obj.variables (default rho_a [mm], rho_f [mm], gamma_deg [deg])
    ev.F, ev.G, ev.valid, ev.rule
    J = obj.jacobian(X)           # (n, k, v): dF / d(variables)

Values are those of `hdopt analyse` (the one engine, `engine.batch`). Derivatives come from the same
engine run with record=True and `derivatives.batch_grad` on it, for every variable (any continuous
config key: the chain rule through the parameter map's rates, `config.parameters.design_rates`): the
implicit function theorem at the numeric solution with the model's partial derivatives from CasADi;
a minimum or maximum (over radii, poses, pairs) takes the derivative of its active element, so the
Jacobian is exact where the metric is smooth and one-sided at a switch of the active element.
An invalid design is `valid == False` with its rule; it never raises and its F, G are NaN.

Smooth variant (`optimise.smoothing_um` = tau > 0, or `Objectives(cfg, smoothing_um=tau)`), for
gradient-based refinement: backlash_max_um becomes the log-sum-exp maximum over the engaged pairs and
interference_margin_um the log-sum-exp minimum over the local least gaps beyond the contact basin's
walls (each refined local minimum and end of engagement there: `backlash.smooth_margin_elements`), both
with temperature tau (um), so their gradients no longer jump where the active pair or local minimum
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
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from ..errors import ConfigError
from ..metrics import (
    DIFFERENTIABLE,
    EXACT_PROFILES,
    FULL_ONLY,
    UM_PER_MM,
    UNDEFINED_RULES,
    resolve,
    split_face,
    split_percentile,
)


def sigma_linear(dm_dp, sigma) -> float:
    """The first-order standard deviation of a metric, sqrt(sum (dm/dp_i sigma_i)^2), from its derivatives
    dm_dp in the toleranced keys p_i and their sigma_i (MODEL.md §11)."""
    return float(np.sqrt(np.sum((np.asarray(dm_dp) * sigma) ** 2)))


@dataclass(frozen=True)
class ObjectiveSpec:
    """An objective's or a constraint's name resolved once: `backlash_max_um@p5` read against the config's
    CS profile is metric backlash_max_um of profile fitted, sense min, at percentile 5 (z = -1.645)."""
    name: str                   # as the config writes it
    metric: str                 # the registry name (`metrics.METRIC`)
    profile: str | None         # its CS profile (a per-profile metric), None for the others
    sense: str                  # "min" or "max"
    percentile: float | None    # of the tolerance model (`x@pN`), None for the plain metric
    z: float | None             # the standard normal quantile of the percentile (p1 -> -2.326)
    bound: float | None = None  # a constraint's bound (G <= 0 feasible), None for an objective
    face: bool = False          # the face's worst section (`x@face`, MODEL.md §12): profile given, the fixed CS

    @classmethod
    def of(cls, name: str, cs_profile: str, bound: float | None = None) -> ObjectiveSpec:
        base, face = split_face(name)
        metric, profile, sense = resolve(base, "given" if face else cs_profile)
        q = split_percentile(base)[1]
        if face and q is not None:
            raise ConfigError("optimise.objectives", name, "a face metric (x@face) has no percentile: use x@face "
                              "or x@pN")
        return cls(name, metric, profile, sense, q, None if q is None else NormalDist().inv_cdf(q / 100.0), bound,
                   face)

    @property
    def key(self) -> tuple[str, str | None]:
        """(metric, profile): the engine's and `derivatives.batch_grad`'s key of its values."""
        return self.metric, self.profile

    def constraint(self, value):
        """G of the value: bound - value for a 'max' metric, value - bound for a 'min' one (<= 0 feasible)."""
        return self.bound - value if self.sense == "max" else value - self.bound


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
        self.variable_keys = [key for key, _ in var.values()]    # their config keys
        self.bounds = [list(b) for _, b in var.values()]
        # each objective and constraint resolved once (metric, profile, sense, percentile)
        prof = self.cfg.analysis.cs_profile
        self.specs = [ObjectiveSpec.of(n, prof) for n in self.cfg.optimise.objectives]
        self.constraint_specs = [ObjectiveSpec.of(n, prof, v) for n, v in self.cfg.optimise.constraints.items()]
        self.names = [s.name for s in self.specs]
        self.senses = [s.sense for s in self.specs]
        self.constraint_names = [s.name for s in self.constraint_specs]
        # robust metrics (`x@p5`): the percentile of the tolerance model by first-order propagation
        self.robust = any(s.z is not None for s in self.specs + self.constraint_specs)
        tol = self.cfg.tolerances()
        self.tolerance_keys = [key for key, _ in tol.values()]
        self._tol_sigma = np.array([s for _, s in tol.values()], dtype=float)
        # the CS profiles the objectives and constraints read: the only ones analysed and differentiated
        self._profiles = tuple(sorted({s.profile for s in self.specs + self.constraint_specs if s.profile}))
        # face metrics (`x@face`): the sections against the design section's fitted CS, or the given CS
        self.has_face = any(s.face for s in self.specs + self.constraint_specs)
        self.face_cs = "given" if self.cfg.analysis.cs_profile == "given" else "fitted"
        if self.has_face and self.robust:
            raise ConfigError("optimise.objectives", self.names, "face metrics (x@face) and percentiles (x@pN) "
                              "do not mix in one run")
        self._model = None

    def __getstate__(self):
        # what a worker needs is the config; the CasADi graphs are rebuilt there
        return {"cfg": self.cfg, "smoothing_um": self.smoothing_um}

    def __setstate__(self, state):
        self.__init__(state["cfg"], state["smoothing_um"])

    # -- values ---------------------------------------------------------------------------------------
    def design(self, x):
        """The Design of the variables' values x (in their config units: mm, deg, coefficients)."""
        from ..config import design_from

        return design_from(self._sections, dict(zip(self.variable_keys, (float(v) for v in x))))


    def face_of(self, x):
        """The face (`model.face.Face`) of the variables' values x (a face key may be a variable)."""
        from ..config import face_from

        return face_from(self._sections, dict(zip(self.variable_keys, (float(v) for v in x))))

    def plain_specs(self) -> list:
        """The objectives and constraints of one section (the design section's)."""
        return [s for s in self.specs + self.constraint_specs if not s.face]

    def face_specs(self) -> list:
        """The objectives and constraints at the face's worst section (`x@face`)."""
        return [s for s in self.specs + self.constraint_specs if s.face]

    def evaluate(self, X, chunk: int | None = None) -> Evaluation:
        """F, G, valid, rule of the designs X (n, v): the engine on all designs at once (`engine.batch`, in
        batches of chunk designs, default `engine.batch.CHUNK`); with robust metrics through a recorded run
        (their sigma_lin from the exact derivatives)."""
        from ..engine.batch import CHUNK, drive

        X = np.atleast_2d(np.asarray(X, dtype=float))
        if self.robust:                  # the values with the derivatives that propagate the tolerances
            return self._evaluate_recorded(X, chunk)
        F, G, valid, rule = self._empty(len(X))
        if self.has_face:                # the design sections, then every section (`problem.face`)
            from .face import FaceRun

            run = FaceRun(self, X, chunk=chunk).run()
            for i, r in enumerate(run.rule):
                rule[i] = r
                if r is None:
                    self._put_row(i, lambda s: run.value(i, s), F, G, valid, rule)
            return Evaluation(F, G, valid, rule)
        drive(self.numerics, self.designs(X), chunk or CHUNK, rule, lambda res: res.metrics,
              lambda i, j, res: self._put_row(i, lambda s: res[s.key][j], F, G, valid, rule), **self.engine_options())
        return Evaluation(F, G, valid, rule)

    def _empty(self, n: int):
        """F, G (NaN), valid (False), rule (None) of n designs."""
        return (np.full((n, len(self.specs)), np.nan), np.full((n, len(self.constraint_specs)), np.nan),
                np.zeros(n, dtype=bool), [None] * n)

    def designs(self, X) -> list:
        """The Design of each row of X (None where a value is not finite)."""
        self.check_columns(X)
        return [self.design(x) if np.all(np.isfinite(x)) else None for x in X]

    def check_columns(self, X) -> None:
        """X's columns must be the variables, in order (a ValueError that names them, not another design)."""
        if np.shape(X)[-1] != len(self.variables):
            raise ValueError(f"X has {np.shape(X)[-1]} columns, the variables are {len(self.variables)}: "
                             f"{', '.join(self.variables)}")

    def engine_options(self, record: bool = False, specs=None, profiles=None, **more) -> dict:
        """The options of `engine.batch.drive` for the metrics of specs (default all the objectives and
        constraints) against the CS profiles (default theirs); more: other options (`Batch`'s)."""
        specs = self.specs + self.constraint_specs if specs is None else specs
        profiles = self._profiles if profiles is None else tuple(profiles)
        return {"profiles": profiles, "full": bool({s.metric for s in specs} & FULL_ONLY), "record": record,
                "smoothing": self.smoothing_um / UM_PER_MM,
                "require_fitted": bool(set(profiles) & set(EXACT_PROFILES)), **more}

    def _put_row(self, i, value, F, G, valid, rule, spread=None) -> None:
        """Row i of F and G from value(spec), valid; or, if one is not finite, its rule (`UNDEFINED_RULES`, e.g.
        working_zone_not_engaged; else "metric_undefined").
        spread(spec): its sigma_lin, for the robust metrics (value + z sigma_lin)."""
        def at(s):
            return value(s) if s.z is None else value(s) + s.z * spread(s)

        f = np.array([at(s) for s in self.specs])
        g = np.array([s.constraint(at(s)) for s in self.constraint_specs])
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(g))):
            undefined = [s.metric for s, v in zip(self.specs + self.constraint_specs, np.r_[f, g])
                         if not np.isfinite(v)]
            rule[i] = next((UNDEFINED_RULES[n] for n in undefined if n in UNDEFINED_RULES), "metric_undefined")
            return
        F[i], G[i], valid[i] = f, g, True

    def _evaluate_recorded(self, X, chunk: int | None = None) -> Evaluation:
        """evaluate through a recorded engine run: the engine's values, and the robust metrics' sigma_lin
        from the exact derivatives with the CS held where it is (each design's own CS: MODEL.md §11)."""
        F, G, valid, rule = self._empty(len(X))

        def put(i, j, out):
            res, m = out
            rates = self.field_rates(X[i], self.tolerance_keys)          # once a design
            self._put_row(i, lambda s: res.metrics[s.key][j], F, G, valid, rule,
                          lambda s: self.spread(m[s.key][1][j], rates))

        keys = [s.key for s in self.specs + self.constraint_specs if s.z is not None]
        self._recorded(X, put, rule, fixed_cs=True, with_values=True, chunk=chunk, keys=keys)
        return Evaluation(F, G, valid, rule)

    # -- derivatives ------------------------------------------------------------------------------------
    @property
    def model(self):
        """The CasADi graphs of the derivatives, with p = rho_a, rho_f, gamma and the other Design fields
        that the variables and the toleranced keys move (`SymbolicModel.fields`: the fields of the parameter
        map, `config.parameters.FIELDS`)."""
        if self._model is None:
            from ..config import design_rates
            from ..derivatives.symbolic import EXTRA_FIELDS, SymbolicModel

            from ..config import FACE_GEOMETRY_KEYS
            from ..model.face import SECTION_FIELDS

            moved = set(design_rates(self._sections, [k for k in self.variable_keys + self.tolerance_keys
                                                      if k not in FACE_GEOMETRY_KEYS]))
            if self.has_face:            # the sections' own parameters
                moved |= set(SECTION_FIELDS)
            self._model = SymbolicModel(self.base, tuple(f for f in EXTRA_FIELDS if f in moved))
        return self._model

    def jacobian(self, X) -> np.ndarray:
        """(n, k, v): dF/d(variables) in their config units (rho_a [mm], rho_f [mm], gamma_deg [deg], and any
        other continuous key's: a coefficient, mm), all designs at once (`derivatives.batch_grad`); NaN rows
        for invalid designs."""
        return self._jacobian(X, self.specs, [1.0] * len(self.specs))

    def constraint_jacobian(self, X) -> np.ndarray:
        """(n, c, v): dG/d(variables) (G = bound - metric for 'max' metrics, metric - bound for 'min')."""
        specs = self.constraint_specs
        return self._jacobian(X, specs, [-1.0 if s.sense == "max" else 1.0 for s in specs])

    def _jacobian(self, X, specs, signs) -> np.ndarray:
        if self.robust:
            raise ConfigError("optimise.objectives", [s.name for s in self.specs + self.constraint_specs
                                                      if s.z is not None],
                              "a percentile (x@pN) has no exact derivative in hdopt: its sigma_lin is made of first "
                              "derivatives, so its gradient needs second ones; refine plain metrics only")
        for s in specs:
            if s.metric not in DIFFERENTIABLE:
                raise ConfigError("optimise.objectives", s.metric, "has no exact derivative in hdopt (yet)")
        X = np.atleast_2d(np.asarray(X, dtype=float))
        signs = np.asarray(signs, dtype=float)
        if self.has_face:                # the design section's or the worst section's (`problem.face`)
            from .face import FaceRun

            run = FaceRun(self, X, jacobian=True).run()
            J = np.full((len(X), len(specs), len(self.variables)), np.nan)
            for i in (i for i, r in enumerate(run.rule) if r is None):
                J[i] = [run.gradient(i, s) for s in specs]
            return J * signs[None, :, None]
        J = self._jacobian_batched(X, specs)                            # (n, k, len(fields))
        D = np.stack([self.field_rates(x, self.variable_keys) for x in X]) if len(X) else \
            np.zeros((0, self.model.n, len(self.variables)))
        return np.einsum("nkf,nfv->nkv", J, D) * signs[None, :, None]

    def field_rates(self, x, keys, section: int | None = None) -> np.ndarray:
        """d field / d key (len(fields), len(keys)) of the model's fields at the design of variables x (of the
        face's section `section`: its w0_scale and fs_shift too), from the parameter map
        (`config.section_rates`; w0 = w0* m (Zc - Zf) / 2 moves with both where both vary); zeros where x is
        not finite."""
        from ..config import section_rates
        from .face import NOT_PARAMETERS

        fields = self.model.fields
        D = np.zeros((len(fields), len(keys)))
        if np.all(np.isfinite(x)):
            values = dict(zip(self.variable_keys, (float(v) for v in x)))
            for f, rates in section_rates(self._sections, list(keys), values, section).items():
                if f not in NOT_PARAMETERS:
                    D[fields.index(f)] = rates
        return D

    def sensitivities(self, X, keys, fixed_cs: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The objectives' plain metrics (n, k) and their exact d/d(keys) (n, k, len(keys)) in the keys'
        config units, with the CS held where it is (fixed_cs: MODEL.md §11's sensitivities; only a CS flank
        offset moves it). keys: any continuous config keys of the tolerance model or the variables."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        V = np.full((len(X), len(self.specs)), np.nan)
        J = np.full((len(X), len(self.specs), len(keys)), np.nan)

        def put(i, j, out):
            res, m = out
            D = self.field_rates(X[i], keys)
            for q, s in enumerate(self.specs):
                V[i, q] = res.metrics[s.key][j]
                J[i, q] = m[s.key][1][j] @ D

        self._recorded(X, put, fixed_cs=fixed_cs, with_values=True, keys=[s.key for s in self.specs])
        return V, J

    def spread(self, grad, rates) -> float:
        """`sigma_linear` over the tolerance model's keys p_i of a metric whose d/d(model fields) is grad, at a
        design whose d field / d p_i are rates (`field_rates`)."""
        return sigma_linear(grad @ rates, self._tol_sigma)

    def differentiable_variables(self) -> bool:
        """Whether every objective and constraint has exact derivatives (in every variable)."""
        return not self.robust and all(s.metric in DIFFERENTIABLE for s in self.specs + self.constraint_specs)

    def _recorded(self, X, put, rule=None, fixed_cs: bool = False, with_values: bool = False,
                  chunk: int | None = None, keys=None) -> None:
        """The engine on designs X with record=True and `derivatives.batch_grad` on each chunk: put(i, j,
        metrics) of design i (the chunk's j-th), {(name, profile): (values, d/dp)} of its chunk (fixed_cs:
        with the CS held, `BatchGradients`; with_values: put(i, j, (engine results, metrics)); keys: the
        (name, profile) pairs needed, default all)."""
        from ..derivatives.batch_grad import BatchGradients
        from ..engine.batch import CHUNK, drive

        def prepare(res):
            grads = BatchGradients(res.record, self.model, fixed_cs=fixed_cs).metrics(keys)
            return (res, grads) if with_values else grads

        drive(self.numerics, self.designs(X), chunk or CHUNK, [None] * len(X) if rule is None else rule,
              prepare, put, **self.engine_options(record=True))

    def _jacobian_batched(self, X, specs) -> np.ndarray:
        """(n, len(specs), np) d metric/dp (p: `SymbolicModel.fields`, mm and rad), many designs at once."""
        J = np.full((len(X), len(specs), self.model.n), np.nan)

        def put(i, j, grads):
            for q, s in enumerate(specs):
                J[i, q] = grads[s.key][1][j]

        self._recorded(X, put)
        return J
