"""The rules of a config that span keys and sections (`cross_checks`), each broken one a `ConfigError`
naming the key, the value and the rule; the keys' own ranges are in `sections`."""
from __future__ import annotations

import math

from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from ..metrics import split_face, split_percentile
from ..model.design import Design
from .messages import to_config_error
from .parameters import CENTRES_KEYS, DESIGN_SECTIONS
from .sections import SHORT_VARIABLES, Config, GearConfig, OptimiseConfig, StudyBase, StudyConfig, continuous_keys


def _field_range(model: type[BaseModel], name: str) -> tuple[str, float, float, str]:
    """(opening bracket, lower, upper, closing bracket) of a field's allowed values."""
    lo, hi, left, right = -math.inf, math.inf, "(", ")"
    for c in model.model_fields[name].metadata:
        for attr, side in (("gt", "("), ("ge", "["), ("lt", ")"), ("le", "]")):
            v = getattr(c, attr, None)
            if v is not None and attr in ("gt", "ge"):
                lo, left = float(v), side
            elif v is not None:
                hi, right = float(v), side
    return left, lo, hi, right


def _design_key(section: str, name: str, value, seen: dict) -> str:
    """The config key a variable or a toleranced parameter names (short names stand for their flexspline
    keys): a continuous design key, named once in `section`; else ConfigError."""
    keys = continuous_keys()
    where = f"{section}.{name}"
    key = SHORT_VARIABLES.get(name, name)
    if key not in keys:
        allowed = ", ".join([*SHORT_VARIABLES, *(k for k in keys if k not in SHORT_VARIABLES.values())])
        sec, _, field = key.partition(".")
        known = sec in DESIGN_SECTIONS and field in Config.model_fields[sec].annotation.model_fields
        what = "is not a continuous design key (a whole number, a choice or a text)" if known else \
            "is not a continuous design key"
        raise ConfigError(where, value, f"{what} (allowed: {allowed})")
    if key in seen:
        raise ConfigError(where, value, f"names the same key as {section}.{seen[key]}")
    seen[key] = name
    return key


def _w0_checks(section: str, seen: dict, values: dict, g: "GearConfig") -> None:
    """w0 varies as the config gives it: gear.w0 (mm) or gear.w0_coefficient, not the other."""
    if "gear.w0_coefficient" in seen and g.w0 is not None:
        raise ConfigError(f"{section}.{seen['gear.w0_coefficient']}", values[seen["gear.w0_coefficient"]],
                          "the config gives gear.w0 (mm), which w0_coefficient does not change: vary gear.w0")
    if "gear.w0" in seen and g.w0 is None:
        raise ConfigError(f"{section}.{seen['gear.w0']}", values[seen["gear.w0"]],
                          "the config gives gear.w0_coefficient: vary gear.w0_coefficient, or give gear.w0")


def _variables_checks(cfg: "Config") -> None:
    """Each variable a continuous design key with [lower < upper] inside the key's range."""
    keys = continuous_keys()
    seen: dict = {}
    for name, b in cfg.optimise.variables.items():
        if b is None:
            continue
        where = f"optimise.variables.{name}"
        key = _design_key("optimise.variables", name, b, seen)
        if not b[0] < b[1]:
            raise ConfigError(where, b, f"needs lower < upper, got [{b[0]:g}, {b[1]:g}]")
        left, lo, hi, right = _field_range(*keys[key])
        if not ((b[0] > lo if left == "(" else b[0] >= lo) and (b[1] < hi if right == ")" else b[1] <= hi)):
            raise ConfigError(where, b, f"must lie inside {left}{lo:g}, {hi:g}{right}")
    _w0_checks("optimise.variables", seen, cfg.optimise.variables, cfg.gear)


def _tolerance_checks(cfg: "Config") -> None:
    """Each toleranced parameter a continuous design key with one distribution; cs: given needs a given CS;
    robust objectives and constraints need a tolerance model."""
    t, seen = cfg.tolerance, {}
    for name, spread in t.parameters.items():
        _design_key("tolerance.parameters", name, spread.model_dump(exclude_none=True), seen)
        if (spread.sd is None) == (spread.plus_minus is None):
            raise ConfigError(f"tolerance.parameters.{name}", spread.model_dump(exclude_none=True),
                              "give one distribution: {sd: s} (normal) or {plus_minus: h} (uniform)")
    _w0_checks("tolerance.parameters", seen, {k: v.model_dump(exclude_none=True) for k, v in t.parameters.items()},
               cfg.gear)
    if t.cs == "given" and cfg.circular.profile != "given":
        raise ConfigError("tolerance.cs", t.cs, "needs circular.profile: given (with circular.given or given_from)")
    robust = [n for n in (*cfg.optimise.objectives, *cfg.optimise.constraints)
              if split_percentile(split_face(n)[0])[1] is not None]
    if robust and not t.parameters:
        raise ConfigError("optimise.objectives" if robust[0] in cfg.optimise.objectives else "optimise.constraints",
                          robust[0], "a percentile needs the tolerance model: give tolerance.parameters")


def _circular_checks(cfg: "Config", d: Design) -> None:
    """circular.profile: given needs a given CS that makes a flank in the band; the given keys need it."""
    c = cfg.circular
    if c.profile == "given" and c.given is None:
        raise ConfigError("circular.given", None, "circular.profile: given needs circular.given (two arcs: "
                                                   "concave, convex) or circular.given_from (a summary.json)")
    if c.profile != "given" and c.given is not None:
        raise ConfigError("circular.given", c.given.model_dump(), "belongs to circular.profile: given")
    if cfg.analysis.cs_profile == "given" and c.profile != "given":
        raise ConfigError("analysis.cs_profile", "given", "needs circular.profile: given (and circular.given)")
    if c.given is not None:
        from ..errors import InvalidDesign
        from ..model.spline import given_flank

        try:
            given_flank(d)
        except InvalidDesign as exc:
            lo, hi = d.band
            raise ConfigError("circular.given", c.given.model_dump(),
                              f"is not a double-arc CS flank across the band R = {lo:.6g} ... {hi:.6g} mm "
                              f"({exc.rule}: {exc.detail})") from None


def _face_checks(cfg: "Config") -> None:
    """The face (MODEL.md §12): the design section on the face, every section in front of the diaphragm;
    `@face` metrics, and face keys as variables or tolerances, need a face section."""
    f = cfg.face
    named = [("optimise.objectives" if n in cfg.optimise.objectives else "optimise.constraints", n)
             for n in (*cfg.optimise.objectives, *cfg.optimise.constraints) if split_face(n)[1]]
    keys = [(f"{where}.{n}", n, v) for where, items in (("optimise.variables", cfg.optimise.variables),
                                                        ("tolerance.parameters", cfg.tolerance.parameters))
            for n, v in items.items() if v is not None and n.startswith("face.")]
    if f is None:
        if named:
            raise ConfigError(named[0][0], named[0][1], "a metric @face needs a face section (face: {width, "
                                                        "sections, diaphragm_distance, ...}, MODEL.md §12)")
        if keys:
            raise ConfigError(keys[0][0], keys[0][2] if not isinstance(keys[0][2], BaseModel)
                              else keys[0][2].model_dump(exclude_none=True), "a face key needs a face section")
        return
    ds = f.design_z()
    if not 0.0 <= ds <= f.width:
        raise ConfigError("face.design_section", ds, f"must lie on the face: inside [0, {f.width:g}] mm (face.width) "
                                                     "from its diaphragm-side edge")
    L = f.diaphragm_distance
    if L is not None and not L - ds > 0.0:
        raise ConfigError("face.diaphragm_distance", L, f"puts a section at or behind the diaphragm: L + z = "
                                                        f"{L - ds:g} mm <= 0 at the diaphragm-side edge "
                                                        f"(z = {-ds:g} mm from the design section)")
    for where, n, _ in keys:
        if n == "face.diaphragm_distance" and L is None:
            raise ConfigError(where, None, "face.diaphragm_distance is null (no coning): give it a value to vary it")
    if cfg.analysis.cs_profile == "conjugate":
        raise ConfigError("analysis.cs_profile", "conjugate",
                          "a face meshes every section with one fixed double-arc CS; the engine cannot hold the "
                          "design section's conjugate CS fixed for the other sections (use fitted or given)")


def _study_checks(s: StudyConfig) -> None:
    """Each sweep has two values or more, each inside its variable's range (that of study.base)."""
    for var, values in s.sweeps.items():
        if len(values) < 2:
            raise ConfigError(f"study.sweeps.{var}", values, "a sweep needs at least two values")
        for i, v in enumerate(values):
            try:
                StudyBase.model_validate({var: v})
            except ValidationError as exc:
                raise ConfigError(f"study.sweeps.{var}[{i}]", v, to_config_error(exc).rule) from None


def cross_checks(cfg: Config) -> None:
    g, f = cfg.gear, cfg.flexspline
    _study_checks(cfg.study)
    if g.w0 is not None and "w0_coefficient" in g.model_fields_set:
        raise ConfigError("gear.w0", g.w0, "give either gear.w0 (mm) or gear.w0_coefficient, not both")
    if g.wave_generator == "ellipse" and g.kinematics != "exact":
        raise ConfigError("gear.kinematics", g.kinematics,
                          "the elliptical wave generator is always exact; small_deformation needs wave_generator: cosine")
    if f.construction == "centres":
        missing = [k for k in CENTRES_KEYS if getattr(f, k) is None]
        if missing:
            raise ConfigError(f"flexspline.{missing[0]}", None,
                              f"construction: centres needs {', '.join(CENTRES_KEYS)} (missing: {', '.join(missing)})")
        clash = [k for k in ("rho_a", "rho_f", "gamma_deg") if k in f.model_fields_set]
        if clash:
            raise ConfigError(f"flexspline.{clash[0]}", getattr(f, clash[0]),
                              "construction: centres takes r1, r2 and derives gamma; leave rho_a, rho_f, gamma_deg out")
    else:
        given = [k for k in CENTRES_KEYS if getattr(f, k) is not None]
        if given:
            raise ConfigError(f"flexspline.{given[0]}", getattr(f, given[0]),
                              "belongs to construction: centres (set flexspline.construction: centres)")
    if g.z_circular <= g.z_flexspline:
        raise ConfigError("gear.z_circular", g.z_circular,
                          f"must be greater than gear.z_flexspline ({g.z_flexspline})")
    d = cfg.design()
    if f.dedendum + f.rim / 2.0 <= 0.0 or d.r_m <= 0.0:
        raise ConfigError("flexspline.dedendum", f.dedendum, "the neutral circle must have a positive radius")
    w0, r_m = d.w0, d.r_m
    if w0 >= r_m:
        key = "gear.w0" if g.w0 is not None else "gear.w0_coefficient"
        raise ConfigError(key, g.w0 if g.w0 is not None else g.w0_coefficient,
                          f"w0 must be smaller than the neutral radius (w0 = {w0:.4g} mm, r_m = {r_m:.4g} mm)")
    _optimise_checks(cfg.optimise)
    _variables_checks(cfg)
    _circular_checks(cfg, d)
    _tolerance_checks(cfg)
    _face_checks(cfg)


def _optimise_checks(o: OptimiseConfig) -> None:
    """Rules of the optimise section that span its keys."""
    k = len(o.objectives)
    if o.select.weights is not None and len(o.select.weights) != k:
        raise ConfigError("optimise.select.weights", o.select.weights,
                          f"needs one weight per objective ({k}: {', '.join(o.objectives)})")
    if o.hv_reference is not None and set(o.hv_reference) != set(o.objectives):
        missing = sorted(set(o.objectives) - set(o.hv_reference))
        extra = sorted(set(o.hv_reference) - set(o.objectives))
        raise ConfigError("optimise.hv_reference", o.hv_reference,
                          "needs a value for every objective and nothing else"
                          + (f" (missing: {', '.join(missing)})" if missing else "")
                          + (f" (not an objective: {', '.join(extra)})" if extra else ""))
    p = o.parallel
    if p.scheduler_address is not None and p.backend != "dask":
        raise ConfigError("optimise.parallel.scheduler_address", p.scheduler_address,
                          "belongs to backend: dask (set optimise.parallel.backend: dask)")
    if o.algorithm == "nsga3" and k < 2:
        raise ConfigError("optimise.algorithm", o.algorithm, "nsga3 needs at least two objectives")

