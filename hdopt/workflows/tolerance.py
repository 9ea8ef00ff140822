"""Manufacturing tolerances (MODEL.md §11): Monte Carlo through the batched engine, and first-order
propagation with the exact Jacobian, of a flexspline meshing with a fixed circular spline.

    result = run_tolerance(cfg, progress=lambda done, total: ...)
    write_tolerance(result, out)              # samples.parquet, tolerance.json, backlash_band.csv

The fixed CS is the nominal design's fitted CS (`tolerance.cs: nominal`) or the config's given one
(`tolerance.cs: given`); a sample perturbs the toleranced keys (any continuous key), and only the
`circular.*` ones move the CS (its flank offset). Every sample and the nominal design are one run of
the engine (`engine.batch.drive`) against that CS as a given profile.

The two probabilities of MODEL.md §11, over the valid samples: of interference (the margin below 0: the
tooth runs into the CS outside its designed contact; the one to constrain) and of overlap (the least gap
below minus the nominal fitted CS's max deviation: any overlap, the designed contact pushed deeper
included). A sample whose flank never engages the fixed CS has neither a least gap nor a margin: it is
no mesh (the flexspline would not drive the CS), so it is invalid (rule `flank_not_engaged`), counted in
`invalid_rules` and in none of the statistics, rather than counted silently as free of interference.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from .. import __version__
from ..config import Config, design_from, face_from, given_arcs, load_config
from ..engine.analysis import analyse
from ..engine.batch import drive
from ..errors import ConfigError, InvalidDesign
from ..metrics import METRIC, METRICS, UM_PER_MM
from .face import mesh_rule

PERCENTILES = (1, 5, 50, 95, 99)
# the metrics of every sample: the zones (of the flexspline alone) and §7's against the fixed CS
ZONE_METRICS = tuple(m.name for m in METRICS if not m.per_profile and m.differentiable)
GAP_METRICS = tuple(m.name for m in METRICS if m.per_profile)
# the ones with a sense have exact derivatives: their sensitivities and sigma_lin
SENSITIVE = tuple(n for n in ZONE_METRICS + GAP_METRICS if METRIC[n].sense is not None)
CHUNK = 500                      # samples a step of the progress bar (a batch of the engine)
INTERFERENCE_THRESHOLD_UM = 0.0  # MODEL.md §11: a margin below it runs into the CS outside the designed contact


@dataclass(frozen=True)
class ToleranceResult:
    samples: pd.DataFrame          # one row a sample: sample, each key's value, the metrics, valid, rule
    band: pd.DataFrame             # j, phi_deg, nominal_um, p5_um, p50_um, p95_um
    summary: dict                  # tolerance.json
    pair_backlash: np.ndarray      # (samples, pairs) um, NaN where a pair is not engaged


def fixed_cs(cfg: Config) -> tuple[tuple[float, ...], float]:
    """The circles (K1x, K1y, R1, K2x, K2y, R2; S2, mm, before any CS flank offset) of the CS the samples
    mesh with, and the max deviation (mm) of the nominal design's fitted CS (minus it: the overlap threshold)."""
    d = cfg.design()
    try:
        a = analyse(replace(d, given_cs=None, cs_offset=0.0), cfg.numerics(), profiles=("fitted",))
    except InvalidDesign as exc:
        raise ConfigError("flexspline", cfg.study_base(), f"the nominal design is invalid: {exc}") from None
    f = a.fitted_cs
    if f is None:
        raise ConfigError("tolerance.cs", cfg.tolerance.cs, "the nominal design has no fitted CS "
                                                            f"({a.fitted_error.rule}: {a.fitted_error.detail})")
    circles = d.given_cs if cfg.tolerance.cs == "given" else f.circles
    return tuple(float(v) for v in circles), float(f.max_dev)


def draw(cfg: Config) -> dict[str, np.ndarray]:
    """{config key: (samples,) values} of the tolerance model: normal about the nominal value with sd, or
    uniform on nominal +- plus_minus, in the key's unit; one generator seeded with tolerance.seed, the keys
    drawn in the order the config gives them."""
    t, sections = cfg.tolerance, cfg.sections()
    rng = np.random.default_rng(t.seed)
    out = {}
    keys = cfg.tolerances()
    for name, spread in t.parameters.items():
        key = keys[name][0]
        sec, field = key.split(".", 1)
        nominal = float(sections[sec][field])
        if spread.sd is not None:
            out[key] = nominal + spread.sd * rng.standard_normal(t.samples)
        else:
            out[key] = nominal + spread.plus_minus * rng.uniform(-1.0, 1.0, t.samples)
    return out


def probabilities(margin_um, least_gap_um, overlap_threshold_um: float) -> dict:
    """MODEL.md §11's two probabilities over the samples given (the valid ones, each with a margin and a
    least gap, µm): `interference_probability` = P(margin < INTERFERENCE_THRESHOLD_UM) and
    `overlap_probability` = P(least gap < overlap_threshold_um), with their thresholds (µm), the samples
    they count (`interfering_samples`, `overlapping_samples`) and over how many (`probability_samples`);
    NaN probabilities without samples. ValueError for a value that is not finite: it would count as no
    interference without saying so (`mesh_rule` makes such a sample invalid first)."""
    margin, least = np.asarray(margin_um, dtype=float), np.asarray(least_gap_um, dtype=float)
    if margin.shape != least.shape or not (np.isfinite(margin).all() and np.isfinite(least).all()):
        raise ValueError("the probabilities count valid samples only, each with a finite margin and least gap")
    n = margin.size
    hits = int(np.sum(margin < INTERFERENCE_THRESHOLD_UM))
    over = int(np.sum(least < overlap_threshold_um))
    return {"interference_probability": hits / n if n else math.nan,
            "interference_threshold_um": INTERFERENCE_THRESHOLD_UM,
            "overlap_probability": over / n if n else math.nan,
            "overlap_threshold_um": float(overlap_threshold_um),
            "interfering_samples": hits, "overlapping_samples": over, "probability_samples": n}


def sensitivity_config(cfg: Config, circles) -> Config:
    """The config whose objectives are the metrics with exact derivatives against the fixed CS (as a
    given profile), for `Objectives.sensitivities`."""
    data = cfg.as_dict()
    data["circular"] = {**data["circular"], "profile": "given", "given_from": None, "given": given_arcs(circles)}
    data["analysis"]["cs_profile"] = "given"
    data["optimise"] = {**data["optimise"], "objectives": list(SENSITIVE), "constraints": {}, "hv_reference": None,
                        "select": {**data["optimise"]["select"], "weights": None}}
    return load_config(data)


def check_config(cfg: Config) -> None:
    """ConfigError unless the config holds a tolerance model that `run_tolerance` can run."""
    if not cfg.tolerance.parameters:
        raise ConfigError("tolerance.parameters", {}, "name at least one toleranced key, e.g. "
                                                      "tolerance: {parameters: {rho_a: {sd: 0.002}}}")
    if cfg.flexspline.construction != "standard":
        raise ConfigError("flexspline.construction", cfg.flexspline.construction,
                          "tolerances need the standard construction (rho_a, rho_f, gamma_deg)")


def run_tolerance(cfg: Config, progress=None, face_progress=None) -> ToleranceResult:
    """Monte Carlo of the tolerance model (every sample and the nominal in one engine run, chunks of
    CHUNK), and the first-order statistics at the nominal design; progress(done, total) after each chunk.
    With a face section, also every sample at every section against the same fixed CS (`face_samples`, a
    second engine run; face_progress(done, total) in samples), its `@face` columns and tolerance.json's
    `face` block; the planar part is the same as without a face."""
    check_config(cfg)
    circles, max_dev = fixed_cs(cfg)
    values = draw(cfg)
    n = cfg.tolerance.samples
    M, pairs, rule = _run_samples(cfg, sample_designs(cfg, values, circles), progress)
    valid = np.array([r is None for r in rule])
    if not valid[-1]:
        raise ConfigError("tolerance.cs", cfg.tolerance.cs,
                          f"the nominal design does not mesh with the fixed CS ({rule[-1]})")
    J = first_order(cfg, circles)
    names = ZONE_METRICS + GAP_METRICS
    samples = pd.DataFrame({"sample": np.arange(n), **{k: v for k, v in values.items()},
                            **{name: M[:n, q] for q, name in enumerate(names)},
                            "valid": valid[:n], "rule": [r or "" for r in rule[:n]]})
    ok = valid[:n]
    summary = _summary(cfg, circles, M, rule, J, max_dev)
    if cfg.face is not None:
        columns, block = face_samples(cfg, values, circles, max_dev, face_progress)
        samples = pd.concat([samples, pd.DataFrame({k: v[:n] for k, v in columns.items()})], axis=1)
        summary["nominal"].update({k: float(v[n]) for k, v in columns.items() if k in block["metrics"]})
        summary["metrics"].update(block.pop("metrics"))
        summary["face"] = block
    return ToleranceResult(samples, backlash_band(cfg, pairs, ok), summary, pairs[:n])


def sample_designs(cfg: Config, values: dict[str, np.ndarray], circles) -> list:
    """The Designs of the samples ({config key: (samples,) values}, `draw`) and, the last, the nominal
    one, each meshing with the fixed CS circles as a given profile."""
    sections = cfg.sections()
    designs = [replace(design_from(sections, {k: float(v[i]) for k, v in values.items()}), given_cs=circles)
               for i in range(cfg.tolerance.samples)]
    designs.append(replace(cfg.design(), given_cs=circles))            # the nominal, the last row
    return designs


def _run_samples(cfg: Config, designs: list, progress=None) -> tuple[np.ndarray, np.ndarray, list]:
    """The metrics M (samples + 1, ZONE_METRICS + GAP_METRICS), the backlash of each pair (samples + 1,
    Zf/4 + 1; um) and the rule of each design (None: valid; `mesh_rule` for one that does not mesh) of
    one engine run of the designs (the nominal last); progress(done, total) after each chunk."""
    n = cfg.tolerance.samples
    names = ZONE_METRICS + GAP_METRICS
    M = np.full((n + 1, len(names)), np.nan)
    nj = cfg.gear.z_flexspline // 4 + 1
    pairs = np.full((n + 1, nj), np.nan)
    rule: list = [None] * (n + 1)
    done = [0]

    def prepare(res):
        done[0] += res.nd
        if progress is not None:
            progress(min(done[0], n), n)
        return res

    def put(i, j, res):
        M[i] = [res.metrics[(name, None if name in ZONE_METRICS else "given")][j] for name in names]
        pairs[i] = res.curves["given"][j]["backlash"] * UM_PER_MM

    drive(cfg.numerics(), designs, CHUNK, rule, prepare, put, profiles=("given",), curves=True, require_fitted=True)
    least_col, margin_col = names.index("least_gap_um"), names.index("interference_margin_um")
    for i in range(n + 1):
        if rule[i] is None:
            rule[i] = mesh_rule(M[i, least_col], M[i, margin_col])
    return M, pairs, rule


def first_order(cfg: Config, circles) -> np.ndarray:
    """(SENSITIVE, tolerance keys): the exact d metric / d key at the nominal design with the CS held
    (its flank offset moves it), in the keys' config units."""
    from ..problem.objectives import Objectives

    obj = Objectives(sensitivity_config(cfg, circles))
    keys = [key for key, _ in cfg.tolerances().values()]
    x0 = np.array([[cfg.flexspline.rho_a, cfg.flexspline.rho_f, cfg.flexspline.gamma_deg]])
    _, J = obj.sensitivities(x0, keys)
    return J[0]                                                        # (metrics, keys)


def statistics(M: np.ndarray, ok: np.ndarray, J: np.ndarray, sigma: np.ndarray) -> dict:
    """{metric: mean, sd, the PERCENTILES over the valid samples' finite values, and sd_linear of the
    SENSITIVE ones (J: `first_order`; sigma: the keys' standard deviations)}."""
    from ..problem.objectives import sigma_linear

    n = len(ok)
    stats = {}
    for q, name in enumerate(ZONE_METRICS + GAP_METRICS):
        v = M[:n, q][ok]
        v = v[np.isfinite(v)]
        row = {"mean": v.mean(), "sd": v.std(ddof=1) if v.size > 1 else math.nan,
               **{f"p{p}": np.percentile(v, p) for p in PERCENTILES}} if v.size else {}
        if name in SENSITIVE:
            s = J[SENSITIVE.index(name)]
            row["sd_linear"] = sigma_linear(s, sigma)
        stats[name] = row
    return stats


def backlash_band(cfg: Config, pairs: np.ndarray, ok: np.ndarray) -> pd.DataFrame:
    """backlash_band.csv: each pair j's angle, the nominal design's backlash (the last row of pairs) and
    the 5th, 50th and 95th percentile over the valid samples (ok), um."""
    n, nj = len(ok), pairs.shape[1]
    band = pd.DataFrame({"j": np.arange(nj), "phi_deg": np.arange(nj) * 360.0 / cfg.gear.z_flexspline,
                         "nominal_um": pairs[n]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)           # a pair engaged in no sample: NaN
        for p in (5, 50, 95):
            band[f"p{p}_um"] = np.nanpercentile(pairs[:n][ok], p, axis=0) if ok.any() else np.nan
    return band


def _summary(cfg: Config, circles, M: np.ndarray, rule: list, J: np.ndarray, max_dev: float) -> dict:
    """tolerance.json of a run: the tolerance model, the fixed CS, the nominal's and the samples' statistics,
    the probabilities, the sensitivities J (`first_order`) and the config (M, rule: `_run_samples`)."""
    t = cfg.tolerance
    n = t.samples
    names = ZONE_METRICS + GAP_METRICS
    least_col, margin_col = names.index("least_gap_um"), names.index("interference_margin_um")
    model = cfg.tolerances()
    keys = [key for key, _ in model.values()]
    sigma = np.array([s for _, s in model.values()])
    ok = np.array([r is None for r in rule[:n]], dtype=bool)
    return {
        "hdopt_version": __version__,
        "samples": n, "seed": t.seed, "valid_samples": int(ok.sum()),
        "invalid_rules": dict(pd.Series([r for r in rule[:n] if r]).value_counts().astype(int)),
        "model": {name: {"key": key, **t.parameters[name].model_dump(exclude_none=True), "sigma": s}
                  for name, (key, s) in model.items()},
        "cs": {"source": t.cs, **given_arcs(circles), "flank_offset_um": cfg.circular.flank_offset_um},
        "nominal": dict(zip(names, M[n])),
        "metrics": statistics(M, ok, J, sigma),
        **probabilities(M[:n, margin_col][ok], M[:n, least_col][ok], -max_dev * UM_PER_MM),
        "sensitivities": {name: dict(zip(keys, J[q])) for q, name in enumerate(SENSITIVE)},
        "sensitivity_units": {name: {key: f"{METRIC[name].unit or '1'} per {_unit(key)}" for key in keys}
                              for name in SENSITIVE},
        "first_order": "sd_linear = sqrt(sum (dm/dp_i sigma_i)^2), exact derivatives at the nominal design, CS fixed",
        "config": cfg.as_dict(),
    }


def _unit(key: str) -> str:
    """The unit of a config key, for the sensitivities (from its name and description)."""
    if key.endswith("_um"):
        return "um"
    if key.endswith("_deg"):
        return "deg"
    from ..config import continuous_keys

    model, field = continuous_keys()[key]
    text = model.model_fields[field].description or ""
    return "mm" if ", mm" in text or text.endswith("mm") or "in mm" in text else "1"


def write_tolerance(r: ToleranceResult, out) -> list:
    """The files of OUTPUTS.md for `hdopt tolerance`, each written atomically."""
    from pathlib import Path

    from ..io.results import atomic_write, write_csv, write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "samples.parquet", lambda tmp: r.samples.to_parquet(tmp, index=False))
    write_json(out / "tolerance.json", r.summary)
    write_csv(out / "backlash_band.csv", r.band)
    return [out / "samples.parquet", out / "tolerance.json", out / "backlash_band.csv"]



def sample_faces(cfg: Config, values: dict[str, np.ndarray], designs: list) -> list:
    """The face (`model.face.Face`) of each sample design (`sample_designs`, the nominal last): the config's
    with the sample's values of the toleranced keys in place (`config.face_from`: its taper, and its face
    geometry where toleranced), as its design has them."""
    sections, n = cfg.sections(), cfg.tolerance.samples
    return [face_from(sections, {k: float(v[i]) for k, v in values.items()} if i < n else None)
            for i in range(len(designs))]


def face_samples(cfg: Config, values: dict[str, np.ndarray], circles, max_dev: float,
                 progress=None) -> tuple[dict[str, np.ndarray], dict]:
    """Every sample and the nominal (the last row) at every section of its face against the fixed CS, in one
    engine run (`workflows.face.face_batch`): the columns {"<metric>@face", "<metric>@face_z_mm" (the worst
    section's value and z, mm), face_valid, face_rule: (samples + 1,)} and tolerance.json's `face` block
    (the face; the valid samples and the rules of the others; MODEL.md §11's probabilities anywhere on the
    face: of the least margin over the sections below 0, of the least least-gap below minus the fit's max
    deviation, with their counts; how often each section is the worst of the margin and of the least gap;
    `metrics`, each "<metric>@face"'s statistics over the face-valid samples, which the caller merges into
    tolerance.json's metrics)."""
    from ..workflows.face import WORST_METRICS, face_batch

    n = cfg.tolerance.samples
    designs = sample_designs(cfg, values, circles)
    faces = sample_faces(cfg, values, designs)
    fb = face_batch(cfg.numerics(), designs, faces, CHUNK, progress)
    if fb.rule[n] is not None:
        raise ConfigError("face", cfg.face.model_dump(), f"the nominal design does not mesh with the fixed CS at "
                                                         f"every section ({fb.rule[n]})")
    worst = fb.worst()
    columns = {}
    for name in WORST_METRICS:
        columns[f"{name}@face"], columns[f"{name}@face_z_mm"] = worst[name]
    ok = np.array([r is None for r in fb.rule[:n]], dtype=bool)
    columns["face_valid"] = np.array([r is None for r in fb.rule])
    columns["face_rule"] = np.array([r or "" for r in fb.rule], dtype=object)
    margin, least = worst["interference_margin_um"][0][:n][ok], worst["least_gap_um"][0][:n][ok]
    f = cfg.face
    block = {"width_mm": f.width, "sections": f.sections, "design_section_mm": f.design_z(),
             "diaphragm_distance_mm": f.diaphragm_distance, "taper_um_per_mm": f.taper_um_per_mm,
             "z_mm": [float(z) for z in faces[n].z],
             "valid_samples": int(ok.sum()),
             "invalid_rules": dict(pd.Series([r for r in fb.rule[:n] if r]).value_counts().astype(int)),
             **probabilities(margin, least, -max_dev * UM_PER_MM),
             "worst_section": {name: _section_counts(worst[name][1][:n][ok])
                               for name in ("interference_margin_um", "least_gap_um")},
             "metrics": {f"{name}@face": _percentiles(worst[name][0][:n][ok]) for name in WORST_METRICS}}
    return columns, block


def _section_counts(z: np.ndarray) -> dict[str, int]:
    """{z (mm, as "%g"): how many samples' worst section it is}, z ascending."""
    zs, counts = np.unique(z, return_counts=True)
    return {f"{v:g}": int(c) for v, c in zip(zs, counts)}


def _percentiles(v: np.ndarray) -> dict:
    """mean, sd and the PERCENTILES of a metric's finite values ({} without any), as `statistics` writes them."""
    v = v[np.isfinite(v)]
    if not v.size:
        return {}
    return {"mean": v.mean(), "sd": v.std(ddof=1) if v.size > 1 else math.nan,
            **{f"p{p}": np.percentile(v, p) for p in PERCENTILES}}
