"""The face's worst sections as objectives and constraints (MODEL.md §12: `metric@face`): their values and
exact Jacobians, for many designs at once (what `Objectives` runs where one of its metrics is `@face`).

    run = FaceRun(obj, X, jacobian=True).run()      # each design's design-section and sections' numbers
    run.value(i, spec), run.gradient(i, spec)       # a plain metric or the worst section's

Each design is analysed at its design section first (the plain metrics, and the fixed CS: the design
section's fitted circles before the flank offset, or the config's given CS), then every section of every
design (`model.face.Face.sections`: the design section's w0 with its section's scale, the taper's shift)
meshes with its design's fixed CS as the given profile, all in batches of the engine. A `metric@face` is
the worst section's value (`metrics.worst_section`). Its derivative is that section's: the section's own
(its w0_scale and fs_shift among the model's parameters) and, where the CS is the design section's fitted
one, the CS's motion with the design section (`BatchGradients`' given_motion: the fitted circles'
derivative, their dependence on w0_scale and fs_shift zero, as the design section's are constants);
each chained to the variables by its own rates (`config.section_rates`).
"""
from __future__ import annotations

import numpy as np

from ..metrics import worst_section
from ..model.face import SECTION_FIELDS

FACE_PROFILE = "given"          # the engine's name of the fixed CS every section meshes with
NOT_PARAMETERS = ("taper",)     # Design fields of the map that are no parameter of the derivatives (`Face`)


class FaceRun:
    """The numbers of designs X (n, v) of Objectives obj whose metrics include `@face` ones: after `run`,
    rule (n,) (None: valid), per design its plain metrics and its sections' metrics {(metric, profile):
    value, or (sections,) values}; with jacobian, also their derivatives in the model's parameters."""

    def __init__(self, obj, X, jacobian: bool = False, chunk: int | None = None):
        from ..engine.batch import CHUNK

        self.obj, self.X, self.jacobian = obj, np.atleast_2d(np.asarray(X, dtype=float)), jacobian
        obj.check_columns(self.X)
        self.chunk = chunk or CHUNK
        n = len(self.X)
        self.rule = [None] * n
        self.faces = [obj.face_of(x) if np.all(np.isfinite(x)) else None for x in self.X]   # `model.face.Face`
        self.plain = [None] * n              # {key: value} of the design section
        self.plain_grad = [None] * n         # {key: (n_p,)} of the design section
        self.circles = [None] * n            # the fixed CS's circles of each design (before the offset)
        self.motion = [None] * n             # d circles / dp (6, n_p), None: held
        self.values = [{} for _ in range(n)]     # {section: {key: value}} of each design
        self.grads = [{} for _ in range(n)]      # {section: {key: (n_p,)}} of each design

    # -- the runs ----------------------------------------------------------------------------------------
    def run(self) -> "FaceRun":
        """The design sections (with the section at z = 0, where the face has one), then the other sections;
        returns self."""
        self.design_sections()
        self.other_sections()
        return self

    def design_sections(self) -> None:
        """Each design at its design section: its plain metrics and its fixed CS (and their derivatives),
        and the section at z = 0 against that CS as the given profile (the design section's own: with the
        fitted CS, its own fitted circles held, `Batch`'s own_cs)."""
        from ..derivatives.batch_grad import BatchGradients
        from ..engine.batch import drive

        obj, fitted = self.obj, self.obj.face_cs == "fitted"
        plain = [s.key for s in obj.plain_specs()]
        keys = self.face_keys()
        profiles = tuple(sorted({p for _, p in plain if p} | {FACE_PROFILE}))

        def prepare(res):
            if not self.jacobian:
                return res, None
            bg = BatchGradients(res.record, obj.model)
            dc = bg.circle_motion() if fitted else None
            motion = held_section_fields(dc, obj.model.fields) if fitted else None
            return res, (bg.metrics(plain + keys, given_motion=motion), motion)

        def put(i, j, out):
            res, grads = out
            self.plain[i] = {key: res.metrics[key][j] for key in plain}
            self.circles[i] = tuple(res.record.circles[j]) if fitted else obj.base.given_cs
            k0 = self.faces[i].design_index()
            if k0 is not None:
                self.values[i][k0] = {key: res.metrics[key][j] for key in keys}
            if grads is not None:
                self.plain_grad[i] = {key: grads[0][key][1][j] for key in plain}
                self.motion[i] = None if grads[1] is None else grads[1][j]
                if k0 is not None:
                    self.grads[i][k0] = {key: grads[0][key][1][j] for key in keys}

        drive(obj.numerics, obj.designs(self.X), self.chunk, self.rule, prepare, put,
              **obj.engine_options(record=True, specs=obj.plain_specs() + obj.face_specs(), profiles=profiles,
                                   fit=fitted, own_cs=fitted, require_fitted=True))

    def other_sections(self) -> None:
        """Every other section of every valid design against its fixed CS, as the given profile, one section
        after another (a batch of one section of many designs shares one wave generator: the engine's
        kinematics on the fixed pose grids, once); a design with an invalid section is invalid (its rule
        and "@face")."""
        obj = self.obj
        for k in range(max((f.n for f in self.faces if f is not None), default=0)):
            owners = [i for i, r in enumerate(self.rule) if r is None and k < self.faces[i].n
                      and k != self.faces[i].design_index()]
            designs = [self.faces[i].sections(obj.design(self.X[i]), self.circles[i])[k] for i in owners]
            rule = self.section_run(designs, owners, k)
            for i, r in zip(owners, rule):
                if r is not None and self.rule[i] is None:
                    self.rule[i] = f"{r}@face"

    def section_run(self, designs, owners, k: int) -> list:
        """Section k of the designs owners (`designs`: their section designs) in batches of the engine; their
        rules."""
        from ..derivatives.batch_grad import BatchGradients
        from ..engine.batch import drive

        obj, keys = self.obj, self.face_keys()
        rule = [None] * len(designs)
        index = {id(d): q for q, d in enumerate(designs)}

        def prepare(res):
            if not self.jacobian:
                return res, None
            rows = [owners[index[id(d)]] for d in res.record.designs.designs]
            motion = np.stack([self.motion[i] for i in rows]) if obj.face_cs == "fitted" else None
            return res, BatchGradients(res.record, obj.model, fixed_cs=True).metrics(keys, given_motion=motion)

        def put(q, j, out):
            res, g = out
            self.values[owners[q]][k] = {key: res.metrics[key][j] for key in keys}
            if g is not None:
                self.grads[owners[q]][k] = {key: g[key][1][j] for key in keys}

        drive(obj.numerics, designs, self.chunk, rule, prepare, put,
              **obj.engine_options(record=self.jacobian, specs=obj.face_specs(), profiles=(FACE_PROFILE,)))
        return rule

    def face_keys(self) -> list:
        """The (metric, profile) keys of the face metrics."""
        return [s.key for s in self.obj.face_specs()]

    # -- the numbers ---------------------------------------------------------------------------------------
    def sections(self, i: int, key) -> list:
        """Design i's values of key (metric, profile) at each section, diaphragm side first."""
        return [self.values[i][k][key] for k in range(self.faces[i].n)]

    def value(self, i: int, spec) -> float:
        """Design i's value of spec: the worst section's for a `@face` spec, else the design section's."""
        if not spec.face:
            return self.plain[i][spec.key]
        v = self.sections(i, spec.key)
        return float(v[worst_section(v, spec.sense)])

    def gradient(self, i: int, spec) -> np.ndarray:
        """d value / d variables (v,) of design i's spec: the worst section's derivative through its rates."""
        obj, x = self.obj, self.X[i]
        if not spec.face:
            return self.plain_grad[i][spec.key] @ obj.field_rates(x, obj.variable_keys)
        k = worst_section(self.sections(i, spec.key), spec.sense)
        return self.grads[i][k][spec.key] @ obj.field_rates(x, obj.variable_keys, section=k)


def held_section_fields(dc: np.ndarray, fields) -> np.ndarray:
    """dc (..., 6, n) of the design section's fitted circles with the columns of the section fields (w0_scale,
    fs_shift) zero: the design section's are constants (1, 0), so the CS does not move with a section's."""
    out = np.array(dc, dtype=float)
    for f in SECTION_FIELDS:
        if f in fields:
            out[..., fields.index(f)] = 0.0
    return out
