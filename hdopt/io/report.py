"""`hdopt report DIR`: one self-contained HTML page of a results folder (OUTPUTS.md), interactive figures.

    path = write_report(folder, progress=print)

The folder's kind follows from what it holds: pareto.csv and run.json (`hdopt optimise`), summary.json
(`hdopt analyse`), study.csv (`hdopt study`), tolerance.json and samples.parquet (`hdopt tolerance`). The page is plotly figures built here (plotly.js inside the
file: it opens from disk with no network) and the data they show, embedded as one JSON block
(`<script id="hdopt-data">`); a little script draws them and, for a front, shows the design a click
points at. Only Parquet, CSV and JSON are read: a folder received from someone else is never unpickled.
For a front, each design's backlash per tooth pair and gap over the path come from the batched engine,
which analyses the front designs again (the run's config, from run.json): all of them up to
`report_front.CURVES_CAP`, past it the marked designs and an even spread (`report_front.spread_rows`); a
click on another design says how to get its curves (`hdopt analyse` with its values). The front
diagnostics (MODEL.md §8) are run.json's, or, for a run.json from before them, computed by the `diagnose`
the caller passes (the CLI: `optimise.diagnostics.from_run`, a layer above this one).
"""
from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ConfigError
from ..metrics import METRIC, PROFILES, TOLERANCE_SUMMARY, TORNADO_METRICS, VARIABLE_LABELS, display_unit
from ..metrics import axis_label as label
from .report_front import CURVES_CAP, LINES_CAP, diagnostics_figures, diagnostics_html, spread_rows

KINDS = ("optimise", "analyse", "study", "tolerance")
REPORT = "report.html"
SYMBOLS = {"knee": "star", "asf": "diamond", "representative": "square"}
MARK_COLOURS = {"knee": "#d62728", "asf": "#ff7f0e", "representative": "#2ca02c"}


def folder_kind(folder: Path) -> str | None:
    """What wrote the folder: "optimise", "analyse", "study", "tolerance", or None."""
    if (folder / "pareto.csv").exists() and (folder / "run.json").exists():
        return "optimise"
    if (folder / "summary.json").exists():
        return "analyse"
    if (folder / "study.csv").exists():
        return "study"
    if (folder / "tolerance.json").exists() and (folder / "samples.parquet").exists():
        return "tolerance"
    return None


def report_kind(folder: Path) -> str:
    """`folder_kind` of a folder there is a report of; ConfigError (DIR, the rule) otherwise."""
    if not folder.is_dir():
        raise ConfigError("DIR", str(folder), "is not a folder")
    kind = folder_kind(folder)
    if kind is None:
        raise ConfigError("DIR", str(folder), "holds no results of hdopt optimise (pareto.csv, run.json), analyse "
                                              "(summary.json), study (study.csv) or tolerance (tolerance.json, "
                                              "samples.parquet)")
    return kind


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(path.name, str(path), f"unreadable ({exc})") from None


def _clean(v):
    """JSON-ready: NaN and infinities as null, numpy scalars and arrays as plain numbers and lists."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, np.ndarray) and v.dtype.kind == "f" and v.ndim == 1:
        return [x if math.isfinite(x) else None for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        if all(type(x) is float for x in v):
            return [x if math.isfinite(x) else None for x in v]
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def _figure(fig) -> dict:
    """A plotly figure as the page draws it: {data, layout}, plain JSON."""
    import plotly.io as pio

    return json.loads(pio.to_json(fig, validate=True))


def _axis(fig, title: str, row=None, col=None, which="x", **kw):
    getattr(fig, f"update_{which}axes")(title_text=title, row=row, col=col, automargin=True, **kw)


def _titled(fig, title: str, x: str, y: str, height: int = 380) -> dict:
    """A one-panel figure with its axis titles (units in them), its title and its legend inside, as JSON."""
    _axis(fig, x)
    _axis(fig, y, which="y")
    fig.update_layout(height=height, margin=dict(l=70, r=20, t=40, b=50), legend=dict(x=0.01, y=0.99),
                      title_text=title)
    return _figure(fig)


# -- optimise ------------------------------------------------------------------------------------------------
CURVE_DECIMALS = 4                   # um and deg: 0.1 nm, 1e-4 deg


def _front_curves(obj, front: pd.DataFrame, ids: np.ndarray, of: int, progress) -> tuple[str, dict, list | None]:
    """(CS profile, {eval_id: {backlash, gap[, gap_phi]}} (um, deg), the gap's poses where every design has the
    same, else None) of the designs of front (their ids), from the batched engine on the run's config
    (Objectives obj), against the CS profile its objectives read; `of`: the front's size, for the message."""
    from ..engine.batch import CHUNK, drive

    prof = obj.cfg.analysis.cs_profile
    designs = [obj.design(x) for x in front[obj.variables].to_numpy()]
    out, phis = {}, {}
    some = "" if len(front) == of else f" of its {of}"
    progress(f"analysing {len(front)} front designs{some} again (batched engine)…")

    def put(i, j, curves):
        c = curves[prof][j]
        if c is not None:
            out[int(ids[i])] = {"backlash": np.round(c["backlash"] * 1e3, CURVE_DECIMALS),
                                "gap": np.round(c["gap"] * 1e3, CURVE_DECIMALS)}
            phis[int(ids[i])] = np.round(np.degrees(c["gap_phi"]), CURVE_DECIMALS)

    errors = drive(obj.numerics, designs, CHUNK, [None] * len(designs), lambda b, res: res["curves"], put,
                   profiles=(prof,), curves=True)
    if errors:
        progress(f"the engine failed on {len(errors)} front designs (no backlash for them): {next(iter(errors.values()))}")
    first = next(iter(phis.values()), None)
    if first is not None and all(np.array_equal(p, first) for p in phis.values()):
        return prof, out, first.tolist()                    # one gear set, one pose grid: once for all
    for i, p in phis.items():
        out[i]["gap_phi"] = p
    return prof, out, None


def front_ids(front: pd.DataFrame) -> np.ndarray:
    """The designs' eval_id; a point the gradient refinement added has none: -1, -2, ... in their order."""
    ev = front["eval_id"].to_numpy(dtype=float)
    missing = ~np.isfinite(ev)
    return np.where(missing, -np.cumsum(missing), np.nan_to_num(ev)).astype(int)


def _marks(selected: dict | None, front: pd.DataFrame, reps: pd.DataFrame | None) -> dict[str, list[int]]:
    """{role: [front row]} of the knee, the ASF choice and the representatives."""
    rows = {}
    for role in ("knee", "asf"):
        e = (selected or {}).get(role)
        if e is not None and e.get("pareto_row") is not None:
            rows[role] = [int(e["pareto_row"])]
    if reps is not None and "pareto_row" in reps:
        rows["representative"] = [int(r) for r, role in zip(reps["pareto_row"], reps.get("role", [""] * len(reps)))
                                  if role not in ("knee", "asf")]
    return {k: [r for r in v if 0 <= r < len(front)] for k, v in rows.items()}


def _hover(names: list[str], variables: list[str]) -> str:
    lines = ["eval_id %{customdata[0]}"]
    lines += [f"{VARIABLE_LABELS.get(v, v)} = %{{customdata[{1 + i}]:.5g}}" for i, v in enumerate(variables)]
    lines += [f"{label(n)} = %{{customdata[{1 + len(variables) + i}]:.5g}}" for i, n in enumerate(names)]
    return "<br>".join(lines) + "<extra>%{fullData.name}</extra>"


def _diagnostics(run: dict, front: pd.DataFrame, diagnose) -> tuple[dict | None, str]:
    """(run.json's front diagnostics, or diagnose(run, front)'s for a run.json without them; where they come
    from, or why there are none)."""
    if run.get("front_diagnostics"):
        return run["front_diagnostics"], "run.json"
    if diagnose is None:
        return None, "not in run.json (written by an hdopt before them): `hdopt report DIR` computes them"
    try:
        return diagnose(run, front), "computed from pareto.csv and run.json's config (run.json has none)"
    except (KeyError, ValueError, ConfigError) as exc:
        return None, f"not in run.json, and pareto.csv does not give them ({str(exc).strip(chr(39))})"


def optimise_page(folder: Path, progress, diagnose=None) -> dict:
    import plotly.graph_objects as go

    from ..config import load_config
    from ..problem.objectives import Objectives

    run = _read_json(folder / "run.json")
    front = pd.read_csv(folder / "pareto.csv")
    selected = _read_json(folder / "selected.json") if (folder / "selected.json").exists() else None
    reps = pd.read_csv(folder / "representatives.csv") if (folder / "representatives.csv").exists() else None
    names, senses = list(run["objectives"]), list(run["senses"])
    variables = list(run.get("variables") or ("rho_a", "rho_f", "gamma_deg"))
    if front.empty:
        raise ConfigError("pareto.csv", str(folder / "pareto.csv"), "holds no feasible design: there is no front to show")
    obj = Objectives(load_config(run["config"]))
    ids = front_ids(front)
    marks = _marks(selected, front, reps)
    first = marks.get("knee", marks.get("asf", [0]))[0]
    F = front[names].to_numpy(dtype=float)
    marked = [first, *(r for rows in marks.values() for r in rows)]
    with_curves = spread_rows(F, marked, CURVES_CAP)
    prof, curves, gap_phi = _front_curves(obj, front.iloc[with_curves], ids[with_curves], len(front), progress)
    progress("drawing…")
    diag, diag_source = _diagnostics(run, front, diagnose)
    custom = np.c_[ids, front[variables].to_numpy(), front[names].to_numpy()]
    hover = _hover(names, variables)
    some = len(with_curves) < len(front)            # the curves of some designs only: those circled
    colour_by = names[3] if len(names) > 3 else names[-1]
    k = len(names)
    # the scatter matrix of the objectives (WebGL: thousands of points), the marked designs on top
    mat = go.Figure()
    trace_ids = []
    dims_of = lambda r: [dict(label=label(n), values=front[n].to_numpy()[r]) for n in names]  # noqa: E731
    circled = [("with curves", with_curves.tolist())] if some else []
    for role, rows in [("front", list(range(len(front)))), *circled, *marks.items()]:
        if not rows:
            continue
        r = np.asarray(rows)
        marker = (dict(size=4, color=front[colour_by].to_numpy()[r], colorscale="Viridis", showscale=True,
                       colorbar=dict(title=dict(text=label(colour_by)), len=0.6)) if role == "front"
                  else dict(size=7, symbol="circle-open", color="#333333", line=dict(width=1)) if role == "with curves"
                  else dict(size=12, symbol=SYMBOLS[role], color=MARK_COLOURS[role], line=dict(width=1, color="black")))
        mat.add_trace(go.Splom(dimensions=dims_of(r), marker=marker, customdata=custom[r], hovertemplate=hover,
                               name=role, showupperhalf=False, diagonal=dict(visible=False)))
        trace_ids.append(ids[r].tolist())
    click = (f"click a circled one for its backlash: the page carries the curves of {len(with_curves)}" if some
             else "click one for its backlash")
    mat.update_layout(height=230 * (k - 1) + 140, margin=dict(l=70, r=20, t=90, b=60), hovermode="closest",
                      dragmode="select", title=dict(text=f"Pareto front: {len(front)} designs ({click})",
                                                    y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.0, x=0.0, xanchor="left"))
    figures = {"front-matrix": _figure(mat)}
    ids_of = {"front-matrix": trace_ids}
    # the 3-D scatter: the first three objectives, coloured by the fourth
    if k >= 3:
        s3 = go.Figure()
        ids3 = []
        for role, rows in [("front", list(range(len(front)))), *marks.items()]:
            if not rows:
                continue
            r = np.asarray(rows)
            marker = (dict(size=3, color=front[colour_by].to_numpy()[r], colorscale="Viridis",
                           colorbar=dict(title=dict(text=label(colour_by)))) if role == "front"
                      else dict(size=8, symbol={"knee": "diamond", "asf": "square", "representative": "circle"}[role],
                                color=MARK_COLOURS[role]))
            s3.add_trace(go.Scatter3d(x=front[names[0]].to_numpy()[r], y=front[names[1]].to_numpy()[r],
                                      z=front[names[2]].to_numpy()[r], mode="markers", marker=marker, name=role,
                                      customdata=custom[r], hovertemplate=hover))
            ids3.append(ids[r].tolist())
        s3.update_layout(height=560, margin=dict(l=0, r=0, t=40, b=0), title_text="The front in 3-D",
                         legend=dict(x=0.0, y=1.0),
                         scene=dict(xaxis_title=label(names[0]), yaxis_title=label(names[1]),
                                    zaxis_title=label(names[2])))
        figures["front-3d"], ids_of["front-3d"] = _figure(s3), ids3
    # parallel coordinates over the variables and the objectives (drag along an axis to brush); past
    # LINES_CAP designs an even spread of them (WebGL lines: their cost grows with their number)
    lines = spread_rows(F, [*marked, *with_curves], LINES_CAP)
    dims = [dict(label=label(c), values=front[c].to_numpy()[lines], range=[float(front[c].min()), float(front[c].max())])
            for c in (*variables, *names)]
    pc = go.Figure(go.Parcoords(dimensions=dims, line=dict(color=front[colour_by].to_numpy()[lines], colorscale="Viridis",
                                                           showscale=True, colorbar=dict(title=dict(text=label(colour_by))))))
    which = ("" if len(lines) == len(front) else
             f": {len(lines)} of the {len(front)} designs, the marked ones and an even spread over each objective")
    pc.update_layout(height=420, margin=dict(l=80, r=80, t=70, b=30),
                     title_text=f"Variables and objectives{which} (drag along an axis to brush)")
    figures["parallel"] = _figure(pc)
    # the hypervolume per generation
    per_gen = (run.get("hypervolume") or {}).get("per_generation") or []
    hv = go.Figure(go.Scatter(x=[g["generation"] for g in per_gen], y=[g["hv"] for g in per_gen], mode="lines+markers",
                              name="hypervolume", hovertemplate="generation %{x}<br>HV %{y:.5f}<extra></extra>"))
    hv.update_layout(showlegend=False)
    figures["hypervolume"] = _titled(hv, "Hypervolume per generation", "generation",
                                     "hypervolume (normalised objectives)", 320)
    # the front diagnostics: the rank correlations, the shares at the bounds
    if diag:
        figures.update({key: _figure(f) for key, f in diagnostics_figures(diag, names, dict(zip(names, senses))).items()})
    # the detail panel's two figures (filled by the page with the design clicked)
    pair_phi = [j * 360.0 / int(run["config"]["gear"]["z_flexspline"]) for j in
                range(int(run["config"]["gear"]["z_flexspline"]) // 4 + 1)]
    det_b = go.Figure(go.Bar(x=pair_phi, y=[None] * len(pair_phi), name="backlash",
                             hovertemplate="φ %{x:.2f}°<br>backlash %{y:.3f} µm<extra></extra>"))
    det_g = go.Figure(go.Scatter(x=[], y=[], mode="lines", name="gap",
                                 hovertemplate="φ %{x:.2f}°<br>gap %{y:.4f} µm<extra></extra>"))
    figures["detail-backlash"] = _titled(det_b, "Backlash per tooth pair", "tooth pair position φ [deg]",
                                         f"backlash ({prof} CS) [µm]", 300)
    figures["detail-gap"] = _titled(det_g, "Gap over the path", "pose φ [deg]",
                                    f"gap of the right flank ({prof} CS) [µm]", 300)
    # the table of the selected designs
    table_rows = []
    for role, rows in marks.items():
        for r in rows:
            table_rows.append({"role": role, "eval_id": int(ids[r]), **{v: float(front[v].iloc[r]) for v in variables},
                               **{n: float(front[n].iloc[r]) for n in names}})
    hv_final = (run.get("hypervolume") or {}).get("final")
    facts = [("evaluations", run.get("evaluations")), ("front designs", len(front)), ("algorithm", run.get("algorithm")),
             ("seed", run.get("seed")), ("hypervolume", hv_final), ("wall time [s]", run.get("wall_time_s"))]
    if some:
        facts.append(("designs with their curves in this page", f"{len(with_curves)} (the marked ones and an even "
                                                                 "spread over each objective; circled)"))
    keys = {name: key for name, (key, _) in obj.cfg.variables().items()}
    return {"kind": "optimise", "title": f"hdopt optimise — {folder.name}", "facts": facts, "figures": figures,
            "ids": ids_of, "curves": curves, "gap_phi": gap_phi, "analysed": ids[with_curves].tolist(),
            "analyse_keys": [keys.get(v, v) for v in variables],
            "diagnostics": diag, "diagnostics_source": diag_source, "lazy": ["front-3d", "parallel"],
            "pair_phi": pair_phi, "first": int(ids[first]), "cs_profile": prof,
            "table": {"columns": ["role", "eval_id", *variables, *names],
                      "labels": ["role", "eval_id", *(label(c) for c in (*variables, *names))], "rows": table_rows},
            "front": {"eval_id": ids.tolist(), **{c: front[c].tolist() for c in (*variables, *names)}},
            "refined": int((ids < 0).sum()),
            "senses": dict(zip(names, senses))}


# -- analyse ------------------------------------------------------------------------------------------------
def analyse_page(folder: Path, progress) -> dict:
    import plotly.graph_objects as go

    from ..config import load_config
    from ..model.spline import fitted_from_circles
    from ..model.wave import build_wave, to_s2

    summary = _read_json(folder / "summary.json")
    cfg = load_config(summary["config"])
    d = cfg.design()
    fs = pd.read_csv(folder / "fs_profile.csv")
    conj = pd.read_csv(folder / "conjugate.csv")
    csc = pd.read_csv(folder / "cs_conjugate.csv")
    bl = pd.read_csv(folder / "backlash.csv")
    gc = pd.read_csv(folder / "gap_curve.csv") if (folder / "gap_curve.csv").exists() else None
    progress("drawing…")
    m = summary["metrics"]
    figures = {}
    # the tooth pair at the figure's pose: the FS flanks moved into S2, the CS flanks
    wave = build_wave(d)
    phi1 = float(wave.phi1_of_phi(np.radians(cfg.analysis.plot_pose_deg)))
    kin = wave.kinematics(np.array([phi1]))
    tp = go.Figure()
    for side in (1.0, -1.0):
        x2, y2 = to_s2(kin, side * fs["x1"].to_numpy(), fs["y1"].to_numpy())
        tp.add_trace(go.Scatter(x=x2, y=y2, mode="lines", line=dict(color="#1f77b4"), name="flexspline",
                                legendgroup="fs", showlegend=side > 0, hoverinfo="skip"))
        tp.add_trace(go.Scatter(x=side * csc["x2"].to_numpy(), y=csc["y2"].to_numpy(), mode="lines",
                                line=dict(color="#d62728"), name="conjugate CS", legendgroup="cc", showlegend=side > 0,
                                hoverinfo="skip"))
    # the double-arc CS flanks as meshed (summary.json's circles: offset already)
    for key, name, colour, dash in (("fitted_cs", "fitted CS", "#2ca02c", "dash"),
                                    ("given_cs", "given CS", "#8e44ad", "dashdot")):
        f = summary.get(key)
        if not f:
            continue
        flank = fitted_from_circles(None, d.band, tuple(f["concave"]["centre"]), f["concave"]["radius"],
                                    tuple(f["convex"]["centre"]), f["convex"]["radius"], (0, 0))
        R = np.linspace(*d.band, 200)
        th = flank.table.theta_at(R)
        for side in (1.0, -1.0):
            tp.add_trace(go.Scatter(x=side * R * np.sin(th), y=R * np.cos(th), mode="lines",
                                    line=dict(color=colour, dash=dash), name=name, legendgroup=key,
                                    showlegend=side > 0, hoverinfo="skip"))
    _axis(tp, "x2 [mm]")
    _axis(tp, "y2 [mm]", which="y", scaleanchor="x", scaleratio=1)
    tp.update_layout(height=520, margin=dict(l=70, r=20, t=40, b=50), legend=dict(x=0.01, y=0.99),
                     title_text=f"Tooth pair at φ = {cfg.analysis.plot_pose_deg:g}° (zoom with the mouse)")
    figures["tooth-pair"] = _figure(tp)
    # the contact map: every contact's flank position against its pose, the zones as bands of u
    cm = go.Figure()
    for seg, colour in (("convex", "rgba(31,119,180,0.08)"), ("tangent", "rgba(127,127,127,0.10)"),
                        ("concave", "rgba(214,39,40,0.08)")):
        u = fs["u"][fs["segment"] == seg]
        if len(u):
            cm.add_hrect(y0=float(u.min()), y1=float(u.max()), fillcolor=colour, line_width=0,
                         annotation_text=seg, annotation_position="right")
    for branch, name in ((1, "primary contact"), (2, "secondary contact")):
        c = conj[conj["branch"] == branch]
        cm.add_trace(go.Scatter(x=c["phi_deg"], y=c["u"], mode="markers", marker=dict(size=4), name=name,
                                hovertemplate="φ %{x:.3f}°<br>u %{y:.4f} mm<extra></extra>"))
    _axis(cm, "pose φ [deg]")
    _axis(cm, "flank position u from the tip [mm]", which="y")
    cm.update_layout(height=420, margin=dict(l=70, r=80, t=40, b=50), legend=dict(x=0.01, y=0.99),
                     title_text=f"Contact map: conjugate length {m['conjugate_length_mm']:.4f} mm, "
                                f"blank zone {m['blank_zone_deg']:.2f}°")
    figures["contact-map"] = _figure(cm)
    # backlash per pair and the gap over the path, both CS profiles
    bf = go.Figure()
    for prof in PROFILES:
        b = bl[(bl["cs_profile"] == prof) & bl["engaged"].astype(bool)]
        if len(b):
            bf.add_trace(go.Scatter(x=b["phi_deg"], y=b["backlash_um"], mode="lines+markers", name=f"{prof} CS",
                                    hovertemplate="pair j at φ %{x:.2f}°<br>backlash %{y:.3f} µm<extra></extra>"))
    zone = cfg.analysis.working_zone_deg
    bf.add_vrect(x0=0.0, x1=zone, fillcolor="rgba(46,204,113,0.12)", line_width=0,
                 annotation_text=f"working zone (φ ≤ {zone:g}°)", annotation_position="top left")
    figures["backlash"] = _titled(bf, "Backlash per tooth pair", "tooth pair position φ [deg]", "backlash [µm]")
    if gc is not None:
        gf = go.Figure()
        for prof in PROFILES:
            g = gc[gc["cs_profile"] == prof]
            if len(g):
                gf.add_trace(go.Scatter(x=g["phi_deg"], y=g["gap_right_um"], mode="lines", name=f"{prof} CS",
                                        hovertemplate="φ %{x:.2f}°<br>gap %{y:.4f} µm<extra></extra>"))
            mp = m.get(prof)
            if mp and mp.get("interference_at_phi_deg") is not None:
                gf.add_trace(go.Scatter(x=[mp["interference_at_phi_deg"]], y=[mp["interference_margin_um"]],
                                        mode="markers", marker=dict(size=11, symbol="x"), name=f"{prof} margin",
                                        hovertemplate="margin %{y:.4f} µm at φ %{x:.2f}°<extra></extra>"))
        figures["gap"] = _titled(gf, "Gap over the path (the margin marked)", "pose φ [deg]",
                                 "gap of the right flank [µm]")
    facts = [("ρa [mm]", summary["design"]["rho_a"]), ("ρf [mm]", summary["design"]["rho_f"]),
             ("γ [deg]", summary["design"]["gamma_deg"]), ("conjugate length [mm]", m["conjugate_length_mm"]),
             ("secondary length [mm]", m["secondary_length_mm"]), ("blank zone [deg]", m["blank_zone_deg"])]
    if "teeth_in_contact" in m:             # (a summary.json written before these metrics has none)
        root = m["root_stress"]
        facts += [("teeth in contact", m["teeth_in_contact"]),
                  ("root stress index Y_F·Y_S", f"{m['root_stress_index']:.4f} (Y_F {root['Y_F']:.4f}, "
                                                f"Y_S {root['Y_S']:.4f}, T at {root['rule']})")]
    for prof in PROFILES:
        mp = m.get(prof)
        if mp:
            if "backlash_cv" in mp:
                facts += [(f"{prof}: working backlash mean / max [µm], cv",
                           f"{mp['backlash_working_mean_um']:.3f} / {mp['backlash_working_max_um']:.3f}, "
                           f"{mp['backlash_cv']:.4f}")]
            facts += [(f"{prof}: backlash mean / std / max [µm]",
                       " / ".join(f"{mp[k]:.3f}" for k in ("backlash_mean_um", "backlash_std_um", "backlash_max_um"))),
                      (f"{prof}: margin [µm] at φ [deg]",
                       f"{mp['interference_margin_um']:.4f} at {mp['interference_at_phi_deg']:.2f}")]
    return {"kind": "analyse", "title": f"hdopt analyse — {folder.name}", "facts": facts, "figures": figures,
            "summary": summary["metrics"],
            "backlash": {c: bl[c].tolist() for c in ("cs_profile", "j", "phi_deg", "backlash_um", "engaged")}}


# -- study ---------------------------------------------------------------------------------------------------
STUDY_METRICS = ("backlash_working_mean_um", "backlash_cv", "interference_margin_um", "teeth_in_contact",
                 "root_stress_index", "backlash_mean_um", "backlash_std_um", "conjugate_length_mm", "blank_zone_deg",
                 "least_gap_um")        # the default objectives and constraint (MODEL.md §8) first, then the old four
STUDY_COLUMNS = 4


def _inline(text: str) -> str:
    """One line of trends.md as HTML: escaped, with its line breaks, bold and italics."""
    s = html.escape(text).replace("&lt;br&gt;", "<br>")
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
    return re.sub(r"\*(.+?)\*", r"<em>\1</em>", s)


def _markdown_tables(text: str) -> str:
    """trends.md as HTML: its headings, its pipe tables as tables, other lines as paragraphs."""
    out, rows = [], []

    def flush():
        if rows:
            head, body = rows[0], [r for r in rows[1:] if not set("".join(r)) <= set("-: ")]
            out.append("<table class='trend'><thead><tr>" + "".join(f"<th>{c}</th>" for c in head)
                       + "</tr></thead><tbody>" + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>"
                                                          for r in body) + "</tbody></table>")
            rows.clear()

    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|"):
            rows.append([_inline(c.strip()) for c in s.strip("|").split("|")])
            continue
        flush()
        if s.startswith("#"):
            level = min(len(s) - len(s.lstrip("#")) + 1, 4)
            out.append(f"<h{level}>{html.escape(s.lstrip('#').strip())}</h{level}>")
        elif s:
            out.append(f"<p>{_inline(s)}</p>")
    flush()
    return "\n".join(out)


def study_page(folder: Path, progress) -> dict:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    df = pd.read_csv(folder / "study.csv")
    progress("drawing…")
    prof = "fitted"
    figures = {}
    metrics = [n for n in STUDY_METRICS if (f"{prof}_{n}" if METRIC[n].per_profile else n) in df]
    for sweep in dict.fromkeys(df["sweep"]):
        s = df[(df["sweep"] == sweep) & df["valid"].astype(bool)].sort_values(sweep)
        rows = max(1, -(-len(metrics) // STUDY_COLUMNS))
        fig = make_subplots(rows=rows, cols=STUDY_COLUMNS, subplot_titles=[label(n) for n in metrics],
                            horizontal_spacing=0.07, vertical_spacing=0.3 / rows)
        for i, n in enumerate(metrics):
            names = [f"{p}_{n}" for p in PROFILES] if METRIC[n].per_profile else [n]
            for col, colour in zip(names, ("#d62728", "#1f77b4")):
                fig.add_trace(go.Scatter(x=s[sweep], y=s[col], mode="lines+markers", name=col.split("_")[0]
                                         if METRIC[n].per_profile else "", line=dict(color=colour),
                                         legendgroup=col.split("_")[0], showlegend=i == 0 and METRIC[n].per_profile,
                                         hovertemplate=f"{label(sweep)} %{{x:.4g}}<br>{label(col)} %{{y:.4g}}<extra></extra>"),
                              row=i // STUDY_COLUMNS + 1, col=i % STUDY_COLUMNS + 1)
            _axis(fig, label(sweep), row=i // STUDY_COLUMNS + 1, col=i % STUDY_COLUMNS + 1)
        fig.update_layout(height=300 * rows + 80, margin=dict(l=60, r=20, t=80, b=50), title_text=f"Sweep of {label(sweep)}",
                          legend=dict(orientation="h", y=1.08, x=1.0, xanchor="right"))
        figures[f"sweep-{sweep}"] = _figure(fig)
    trends = (folder / "trends.md").read_text(encoding="utf-8") if (folder / "trends.md").exists() else ""
    facts = [("designs", len(df)), ("valid", int(df["valid"].astype(bool).sum())),
             ("sweeps", ", ".join(dict.fromkeys(df["sweep"])))]
    return {"kind": "study", "title": f"hdopt study — {folder.name}", "facts": facts, "figures": figures,
            "trends_html": _markdown_tables(trends), "study": {c: df[c].tolist() for c in df.columns}}


# -- tolerance -----------------------------------------------------------------------------------------------
STAT_COLUMNS = ("nominal", "mean", "sd", "sd_linear", "p1", "p5", "p50", "p95", "p99")
STAT_LABELS = ("nominal", "mean", "σ Monte Carlo", "σ first order", "p1", "p5", "p50", "p95", "p99")
RISES, FALLS = "#27ae60", "#c0392b"                      # the metric rises / falls with the key (as the PNG's)
INTERFERES, CLEAR = "#d62728", "#1f77b4"
UNITS = {"um": "µm", "mm": "mm", "deg": "deg", "1": ""}


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _legend_once(fig):
    """add(trace, group, row, col): a trace in a subplot, its legend entry shown for the group's first only."""
    shown = set()

    def add(trace, group, r, c):
        trace.update(legendgroup=group, showlegend=group not in shown)
        shown.add(group)
        fig.add_trace(trace, row=r, col=c)

    return add


def _key_label(key: str) -> str:
    """A toleranced config key as an axis title: a design variable's label (ρa [mm]), else its section and
    its field's words with their unit ('gear w0 coefficient', 'circular flank offset [µm]')."""
    section, _, field = key.rpartition(".")
    if section == "flexspline" and field in VARIABLE_LABELS:
        return VARIABLE_LABELS[field]
    return (f"{section} " if section else "") + label(field)


def _key_unit(summary: dict, key: str) -> str:
    """The key's unit (µm, mm, deg or ''), from tolerance.json's sensitivity_units ('um per mm')."""
    for units in (summary.get("sensitivity_units") or {}).values():
        if key in units:
            return UNITS.get(str(units[key]).rpartition(" per ")[2], "")
    return display_unit(key)


def _read_samples(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path)
    except (OSError, ValueError, ImportError) as exc:
        raise ConfigError(path.name, str(path), f"unreadable ({exc})") from None


def _nominal_value(summary: dict, key: str):
    """The key's nominal value: the config as run (tolerance.json's config), None where it does not say."""
    section, _, field = key.rpartition(".")
    v = ((summary.get("config") or {}).get(section) or {}).get(field)
    return float(v) if _finite(v) else None


PROBABILITIES = (("interference", "interfering", "margin"), ("overlap", "overlapping", "least gap"))
OLD_JSON = "not in this tolerance.json, written before MODEL.md §11 had two probabilities (run hdopt tolerance again)"


def _probabilities(summary: dict) -> dict:
    """MODEL.md §11's two probabilities in tolerance.json: {"interference" | "overlap": (P, threshold µm,
    samples counted)}, None where the file does not say. A tolerance.json from before the two (no
    overlap_probability) called the least gap's share the interference probability: that is the overlap
    one, and its interference probability (the margin's) is unknown."""
    if "overlap_probability" not in summary and "interference_probability" in summary:
        return {"interference": (None, None, None),
                "overlap": (summary["interference_probability"], summary.get("interference_threshold_um"), None)}
    return {kind: (summary.get(f"{kind}_probability"), summary.get(f"{kind}_threshold_um"), summary.get(f"{count}_samples"))
            for kind, count, _ in PROBABILITIES}


def _tolerance_histograms(ok: pd.DataFrame, summary: dict) -> dict:
    """Each summary metric's Monte Carlo histogram (density), its nominal value, the first order normal
    (mean nominal, sd_linear) over it; the margin's panel marks the interference threshold (0), the least
    gap's the overlap threshold (MODEL.md §11)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = [n for n in TOLERANCE_SUMMARY if n in ok]
    stats, nominal = summary["metrics"], summary["nominal"]

    def title(n):
        st = stats.get(n) or {}
        sds = [f"{st[k]:.3g} {w}" for k, w in (("sd", "MC"), ("sd_linear", "first order")) if _finite(st.get(k))]
        return label(n) + (f": σ {' / '.join(sds)}" if sds else "")

    fig = make_subplots(rows=2, cols=3, subplot_titles=[title(n) for n in names], horizontal_spacing=0.08,
                        vertical_spacing=0.2)
    probs = _probabilities(summary)
    marks = {"interference_margin_um": ("interference", "margin", "black"), "least_gap_um": ("overlap", "least gap", "#8e44ad")}
    add = _legend_once(fig)

    for i, n in enumerate(names):
        r, c = i // 3 + 1, i % 3 + 1
        v = ok[n].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        nom, sd = nominal.get(n), (stats.get(n) or {}).get("sd_linear")
        top = 0.0
        if v.size:
            lo, hi = float(v.min()), float(v.max())
            bins = int(np.clip(round(math.sqrt(v.size)), 10, 40))
            width = (hi - lo) / bins if hi > lo else max(abs(lo), 1.0) * 1e-3
            # the largest sample inside the last bin (plotly's bins are closed on the left only)
            edges = lo + width * np.arange(bins + 1) - (0.0 if hi > lo else bins / 2 * width)
            edges[-1] = max(edges[-1], hi) + 1e-9 * width
            top = float(np.histogram(v, edges, density=True)[0].max())
            add(go.Histogram(x=v, xbins=dict(start=float(edges[0]), end=float(edges[-1]), size=width),
                             histnorm="probability density", marker=dict(color="#95a5a6"), opacity=0.85,
                             name="Monte Carlo", hovertemplate=f"{label(n)} %{{x}}<br>density %{{y:.4g}}"
                                                               "<extra>Monte Carlo</extra>"), "mc", r, c)
        if _finite(sd) and sd > 0 and _finite(nom):
            x = np.linspace(nom - 4 * sd, nom + 4 * sd, 161)
            y = np.exp(-0.5 * ((x - nom) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
            top = max(top, float(y.max()))
            add(go.Scatter(x=x, y=y, mode="lines", line=dict(color="#2c3e50", width=1.5),
                           name="first order: normal (nominal, σ first order)",
                           hovertemplate=f"{label(n)} %{{x:.4g}}<br>density %{{y:.4g}}<extra>first order</extra>"),
                "normal", r, c)
        height = 1.08 * top if top > 0 else 1.0
        if _finite(nom):
            add(go.Scatter(x=[nom, nom], y=[0.0, height], mode="lines", line=dict(color="#c0392b", width=2),
                           name="nominal", hovertemplate=f"nominal {label(n)} %{{x:.5g}}<extra></extra>"),
                "nominal", r, c)
        kind, what, colour = marks.get(n, (None, None, None))
        prob, thr, _ = probs[kind] if kind else (None, None, None)
        if _finite(thr):
            add(go.Scatter(x=[thr, thr], y=[0.0, height], mode="lines", line=dict(color=colour, width=1.5, dash="dot"),
                           name=f"{kind} threshold ({what} < {thr:.3g} µm)" + (f": P = {prob:.1%}" if _finite(prob) else ""),
                           hovertemplate=f"{kind} threshold %{{x:.4g}} µm<extra></extra>"), kind, r, c)
        _axis(fig, label(n), row=r, col=c)
        _axis(fig, f"density [1/{display_unit(n)}]" if display_unit(n) else "density", row=r, col=c, which="y")
    fig.update_annotations(font_size=12)
    fig.update_layout(height=660, margin=dict(l=60, r=20, t=110, b=50), barmode="overlay",
                      title=dict(text=f"The summary metrics over {len(ok)} valid samples (Monte Carlo) and to first "
                                      "order", y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.07, x=0.0, xanchor="left"))
    return _figure(fig)


def _tolerance_band(band: pd.DataFrame) -> dict:
    """The backlash of each tooth pair: the 5 … 95 % band of the samples, their median, the nominal."""
    import plotly.graph_objects as go

    col = lambda c: band[c].to_numpy(dtype=float) if c in band else np.full(len(band), np.nan)  # noqa: E731
    phi, p5, p50, p95, nom = (col(c) for c in ("phi_deg", "p5_um", "p50_um", "p95_um", "nominal_um"))
    j = band["j"].to_numpy() if "j" in band else np.arange(len(band))
    fig = go.Figure()
    hover = "pair %{customdata} at φ %{x:.2f}°<br>%{fullData.name}: %{y:.3f} µm<extra></extra>"
    both = np.isfinite(p5) & np.isfinite(p95)
    fig.add_trace(go.Scatter(x=phi[both], y=p95[both], mode="lines", line=dict(width=0.5, color="#3498db"),
                             name="p95", customdata=j[both], hovertemplate=hover, showlegend=False))
    fig.add_trace(go.Scatter(x=phi[both], y=p5[both], mode="lines", line=dict(width=0.5, color="#3498db"),
                             fill="tonexty", fillcolor="rgba(52,152,219,0.25)", name="p5 … p95 of the samples",
                             customdata=j[both], hovertemplate=hover.replace("%{fullData.name}", "p5")))
    for y, name, style in ((p50, "p50 (median)", dict(line=dict(color="#2980b9", dash="dash"), mode="lines")),
                           (nom, "nominal", dict(line=dict(color="#c0392b"), mode="lines+markers",
                                                 marker=dict(size=5)))):
        m = np.isfinite(y)
        fig.add_trace(go.Scatter(x=phi[m], y=y[m], name=name, customdata=j[m], hovertemplate=hover, **style))
    fig.add_hline(y=0.0, line=dict(color="black", width=1))
    fig.update_layout(hovermode="x")
    engaged = int(both.sum())
    return _titled(fig, f"Backlash per tooth pair under the tolerances ({engaged} of {len(band)} pairs engaged in "
                        "some sample)", "tooth pair position φ [deg]", "backlash [µm] (< 0: interference)", 420)


def _tolerance_tornado(summary: dict) -> dict:
    """Each toleranced key's first order share of a metric's spread, |∂m/∂p|·σ, largest on top; green where
    the metric rises with the key, red where it falls."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from .results import first_order_shares

    model, sens = summary["model"], summary.get("sensitivities") or {}
    names = [n for n in TORNADO_METRICS if n in sens]
    if not names:
        return {}

    def title(n):
        sd = (summary["metrics"].get(n) or {}).get("sd_linear")
        return label(n) + (f": σ first order {sd:.3g}" if _finite(sd) else "")

    fig = make_subplots(rows=1, cols=len(names), subplot_titles=[title(n) for n in names], horizontal_spacing=0.17)
    shown = set()
    for c, n in enumerate(names, start=1):
        # the plot's first category is at the bottom: the smallest share first
        rows = [(share, s, sigma, _key_label(key), key) for share, s, sigma, _, key in first_order_shares(summary, n)]
        for rises, colour, legend in ((True, RISES, "the metric rises with the key"),
                                      (False, FALLS, "the metric falls with the key")):
            sel = [r for r in rows if (r[1] >= 0) == rises]
            if not sel:
                continue
            custom = [[r[4], r[1], r[2], _key_unit(summary, r[4]) or "1", r[1] * r[2], _key_unit(summary, r[4])]
                      for r in sel]
            fig.add_trace(go.Bar(x=[r[0] for r in sel], y=[r[3] for r in sel], orientation="h",
                                 marker=dict(color=colour), name=legend, legendgroup=legend,
                                 showlegend=legend not in shown, customdata=custom,
                                 hovertemplate=f"%{{customdata[0]}}<br>∂m/∂p = %{{customdata[1]:.4g}} {display_unit(n)} per "
                                               f"%{{customdata[3]}}<br>σ = %{{customdata[2]:.4g}} %{{customdata[5]}}"
                                               f"<br>|∂m/∂p|·σ = %{{x:.4g}} {display_unit(n)}<extra>{label(n)}</extra>"),
                          row=1, col=c)
            shown.add(legend)
        _axis(fig, f"|∂m/∂p|·σ [{display_unit(n)}]" if display_unit(n) else "|∂m/∂p|·σ", row=1, col=c)
        _axis(fig, "", row=1, col=c, which="y", categoryorder="array", categoryarray=[r[3] for r in rows])
    fig.update_annotations(font_size=12)
    fig.update_layout(height=max(340, 46 * len(model) + 170), barmode="overlay", margin=dict(l=60, r=20, t=110, b=50),
                      title=dict(text="First order sensitivities: each toleranced key's |∂m/∂p|·σ (largest on top)",
                                 y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.1, x=0.0, xanchor="left"))
    return _figure(fig)


def _tolerance_scatter(ok: pd.DataFrame, summary: dict) -> dict:
    """The interference margin of every valid sample against each toleranced key's sampled value (small
    multiples), the interfering samples (margin below the interference threshold, 0: MODEL.md §11) in red,
    the threshold, and the first order line through the nominal design."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    metric = "interference_margin_um"
    keys = [m["key"] for m in summary["model"].values() if m["key"] in ok]
    if metric not in ok or not keys:
        return {}
    y = ok[metric].to_numpy(dtype=float)
    sample = ok["sample"].to_numpy() if "sample" in ok else np.arange(len(ok))
    thr, nom = _probabilities(summary)["interference"][1], summary["nominal"].get(metric)
    slope = (summary.get("sensitivities") or {}).get(metric) or {}
    hits = y < thr if _finite(thr) else np.zeros(len(y), bool)
    groups = ((~hits, CLEAR, f"no interference (margin ≥ {thr:.3g} µm)"), (hits, INTERFERES, f"interference (margin < "
              f"{thr:.3g} µm)")) if _finite(thr) else ((~hits, CLEAR, "samples (no interference threshold in the file)"),)

    def title(key):
        x = ok[key].to_numpy(dtype=float)
        m = np.isfinite(x) & np.isfinite(y)
        r = float(np.corrcoef(x[m], y[m])[0, 1]) if m.sum() > 2 and x[m].std() > 0 and y[m].std() > 0 else math.nan
        return _key_label(key) + (f": r = {r:+.2f}" if math.isfinite(r) else "")

    cols = min(3, len(keys))
    nrows = -(-len(keys) // cols)
    fig = make_subplots(rows=nrows, cols=cols, subplot_titles=[title(k) for k in keys], horizontal_spacing=0.08,
                        vertical_spacing=0.22 if nrows > 1 else 0.1)
    add = _legend_once(fig)

    for i, key in enumerate(keys):
        r, c = i // cols + 1, i % cols + 1
        x = ok[key].to_numpy(dtype=float)
        unit = _key_unit(summary, key)
        hover = (f"sample %{{customdata}}<br>{key} = %{{x:.6g}} {unit}<br>margin %{{y:.4g}} µm"
                 "<extra>%{fullData.name}</extra>")
        for sel, colour, name in groups:
            if sel.any():
                add(go.Scattergl(x=x[sel], y=y[sel], mode="markers", marker=dict(size=4, color=colour, opacity=0.6),
                                 name=name, customdata=sample[sel], hovertemplate=hover), name, r, c)
        fx = x[np.isfinite(x)]
        if fx.size:
            span = np.array([fx.min(), fx.max()])
            if _finite(thr):
                add(go.Scatter(x=span, y=[thr, thr], mode="lines", line=dict(color="black", width=1.2, dash="dot"),
                               name=f"interference threshold ({thr:.3g} µm)",
                               hovertemplate="threshold %{y:.4g} µm<extra></extra>"), "threshold", r, c)
            x0, s = _nominal_value(summary, key), slope.get(key)
            if x0 is not None and _finite(nom):
                if _finite(s):
                    add(go.Scatter(x=span, y=nom + s * (span - x0), mode="lines", line=dict(color="#2c3e50", width=1.5),
                                   name="first order through the nominal (the other keys nominal)",
                                   hovertemplate=f"slope {s:.4g} µm per {unit or '1'}<extra>first order</extra>"),
                        "first", r, c)
                # WebGL as the samples: drawn over them (an SVG marker would be under their canvas)
                add(go.Scattergl(x=[x0], y=[nom], mode="markers", name="nominal",
                               marker=dict(size=12, symbol="star", color="#ff7f0e", line=dict(width=1, color="black")),
                               hovertemplate=f"nominal: {key} = %{{x:.6g}} {unit}<br>margin %{{y:.4g}} µm"
                                             "<extra></extra>"), "nominal", r, c)
        _axis(fig, _key_label(key), row=r, col=c)
        if c == 1:
            _axis(fig, label(metric), row=r, col=c, which="y")
    fig.update_annotations(font_size=12)
    fig.update_layout(height=330 * nrows + 150, margin=dict(l=70, r=20, t=120, b=50), hovermode="closest",
                      title=dict(text="Which key drives interference: the interference margin of each sample against "
                                      "each key (r: their correlation)", y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.04 + 0.02 * (nrows == 1), x=0.0,
                                  xanchor="left"))
    return _figure(fig)


def _stats_rows(summary: dict) -> list[dict]:
    """One row a metric: nominal, Monte Carlo mean, σ and percentiles, first order σ (the summary metrics first)."""
    stats, nominal = summary["metrics"], summary["nominal"]
    order = [n for n in TOLERANCE_SUMMARY if n in stats] + [n for n in stats if n not in TOLERANCE_SUMMARY]
    return [{"metric": n, "label": label(n), "nominal": nominal.get(n),
             **{k: (stats[n] or {}).get(k) for k in STAT_COLUMNS[1:]}} for n in order]


def _stats_table(table: dict) -> str:
    def cell(v):
        return f"<td class='num'>{html.escape(_fact(float(v)) if _finite(v) else '—')}</td>"

    head = "".join(f"<th>{html.escape(x)}</th>" for x in ("metric", *table["labels"]))
    body = "".join("<tr><th>" + html.escape(r["label"]) + "</th>" + "".join(cell(r[c]) for c in table["columns"])
                   + "</tr>" for r in table["rows"])
    return f"<table class='trend' id='tolerance-stats'><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def tolerance_page(folder: Path, progress) -> dict:
    summary = _read_json(folder / "tolerance.json")
    missing = [k for k in ("model", "nominal", "metrics") if not isinstance(summary.get(k), dict)]
    if missing:
        raise ConfigError("tolerance.json", str(folder / "tolerance.json"), f"lacks {', '.join(missing)}")
    samples = _read_samples(folder / "samples.parquet")
    band_path = folder / "backlash_band.csv"
    band = pd.read_csv(band_path) if band_path.exists() else None
    progress("drawing…")
    ok = samples[samples["valid"].astype(bool)] if "valid" in samples else samples
    figures = {"tol-histograms": _tolerance_histograms(ok, summary)}
    if band is not None:
        figures["tol-band"] = _tolerance_band(band)
    figures["tol-tornado"] = _tolerance_tornado(summary)
    figures["tol-scatter"] = _tolerance_scatter(ok, summary)
    figures = {k: v for k, v in figures.items() if v}
    n, valid = summary.get("samples", len(samples)), summary.get("valid_samples", len(ok))
    probs = _probabilities(summary)
    cs = summary.get("cs") or {}
    text = {}                                           # kind: (P, threshold, the fact)
    for kind, _, what in PROBABILITIES:
        p, t, k = probs[kind]
        pt, tt = f"{p:.1%}" if _finite(p) else "—", f"{t:.4g} µm" if _finite(t) else "—"
        count = f": {k} of {valid} valid samples" if isinstance(k, int) else ""
        text[kind] = (pt, tt, f"{pt} ({what} < {tt}{count})" if p is not None else f"— ({OLD_JSON})")
    facts = [("samples", n), ("valid samples", valid), ("seed", summary.get("seed")),
             ("fixed CS", cs.get("source")), ("interference probability", text["interference"][2]),
             ("overlap probability", text["overlap"][2])]
    if summary.get("invalid_rules"):
        facts.append(("invalid samples by rule", ", ".join(f"{k}: {v}" for k, v in summary["invalid_rules"].items())))
    if band is None:
        facts.append(("backlash band", "— (no backlash_band.csv)"))
    facts.append(("toleranced keys", ", ".join(
        f"{m['key']} (" + (f"σ {m['sd']:g}" if "sd" in m else f"± {m.get('plus_minus', m.get('sigma')):g}")
        + (f" {_key_unit(summary, m['key'])}" if _key_unit(summary, m['key']) else "") + ")"
        for m in summary["model"].values())))
    headline = ((f"Interference probability {text['interference'][0]}: the share of the {valid} valid samples whose "
                 f"interference margin is below {text['interference'][1]}" if probs["interference"][0] is not None else
                 f"Interference probability (the share of the {valid} valid samples whose interference margin is "
                 f"below 0): {OLD_JSON}")
                + " — the tooth runs into the CS outside its designed contact (the one to constrain). Overlap "
                f"probability {text['overlap'][0]}: the share whose least gap is below {text['overlap'][1]} (minus the "
                "largest deviation of the nominal design's fitted CS from its conjugate) — any overlap, the designed "
                "contact pushed deeper included (a preload).")
    rows = _stats_rows(summary)
    return {"kind": "tolerance", "title": f"hdopt tolerance — {folder.name}", "facts": facts, "figures": figures,
            "headline": headline,
            "tolerance": {"samples": n, "valid_samples": valid, "seed": summary.get("seed"), "cs_source": cs.get("source"),
                          **{name: v for kind, count, _ in PROBABILITIES for name, v in
                             zip((f"{kind}_probability", f"{kind}_threshold_um", f"{count}_samples"), probs[kind])}},
            "band": None if band is None else {c: band[c].tolist() for c in band.columns},
            "table": {"columns": list(STAT_COLUMNS), "labels": list(STAT_LABELS), "rows": rows}}


# -- the page ---------------------------------------------------------------------------------------------------
def write_report(folder: str | Path, progress=lambda message: None, diagnose=None) -> Path:
    """Write folder/report.html for the folder of `hdopt optimise`, `analyse`, `study` or `tolerance`;
    ConfigError for a folder that holds none of them. diagnose(run, front): the front diagnostics of an
    optimise folder whose run.json has none (`optimise.diagnostics.from_run`; None: the page says so)."""
    import plotly.offline

    folder = Path(folder)
    kind = report_kind(folder)
    progress(f"reading the {kind} folder…")
    page = {"optimise": lambda f, p: optimise_page(f, p, diagnose), "analyse": analyse_page, "study": study_page,
            "tolerance": tolerance_page}[kind](folder, progress)
    progress("writing report.html…")
    data = json.dumps(_clean(page), separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    facts = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fact(v))}</td></tr>"
                    for k, v in page["facts"])
    text = (TEMPLATE.replace("@TITLE@", html.escape(page["title"])).replace("@FACTS@", facts)
            .replace("@BODY@", BODIES[kind](page)).replace("@DATA@", data)
            .replace("@PLOTLY@", plotly.offline.get_plotlyjs()).replace("@SCRIPT@", SCRIPT))
    from .results import atomic_write

    path = folder / REPORT
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return path


def _fact(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else "—"
    return "—" if v is None else str(v)


def _divs(page, ids) -> str:
    return "".join(f"<div class='fig' id='{i}'></div>" for i in ids if i in page["figures"])


BODIES = {
    "optimise": lambda p: (
        "<div class='row'><div class='main'>" + _divs(p, ["front-matrix"]) + "</div>"
        "<div class='side' id='detail'><h2>Design <span id='detail-id'>—</span></h2>"
        "<p id='detail-note'>Click a design in the scatter matrix, the 3-D view or the table (negative eval_id: a "
        "point the gradient refinement added).</p><pre id='detail-command' hidden></pre>"
        + _divs(p, ["detail-backlash", "detail-gap"]) + "</div></div>"
        + "<h2>Front diagnostics</h2><div id='diagnostics'>"
        + diagnostics_html(p["diagnostics"], p["diagnostics_source"])
        + (f"<p class='note'>({html.escape(p['diagnostics_source'])})</p>" if p["diagnostics"]
           and p["diagnostics_source"] != "run.json" else "")
        + "<div class='row'><div class='half'>" + _divs(p, ["diag-spearman"]) + "</div><div class='half'>"
        + _divs(p, ["diag-bounds"]) + "</div></div></div>"
        + _divs(p, ["front-3d", "parallel", "hypervolume"])
        + "<h2>Selected designs</h2><p>The knee, the ASF choice and the representatives (click a header to sort, "
          "a row to show the design).</p><table id='selected' class='sortable'></table>"),
    "analyse": lambda p: _divs(p, ["tooth-pair", "contact-map", "backlash", "gap"]),
    "study": lambda p: _divs(p, [k for k in p["figures"]]) + "<h2>Trend tables</h2>" + p["trends_html"],
    "tolerance": lambda p: (
        f"<p class='headline'>{html.escape(p['headline'])}</p>"
        + _divs(p, ["tol-histograms", "tol-band", "tol-tornado", "tol-scatter"])
        + "<h2>Statistics per metric</h2><p>Monte Carlo over the valid samples (σ: their standard deviation, "
          "p1 … p99: their percentiles) beside the first order σ (exact derivatives at the nominal design, the CS "
          "held).</p>" + _stats_table(p["table"])),
}

TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>@TITLE@</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body { font-family: system-ui, -apple-system, Segoe UI, Roboto, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.5em; margin-bottom: 0.3em; } h2 { font-size: 1.15em; }
table.facts th { text-align: left; padding-right: 1.5em; font-weight: 600; }
.row { display: flex; gap: 1.5em; align-items: flex-start; flex-wrap: wrap; }
.main { flex: 3 1 600px; min-width: 0; } .side { flex: 2 1 380px; min-width: 0; position: sticky; top: 0; }
.fig { width: 100%; margin: 0.6em 0; } .half { flex: 1 1 460px; min-width: 0; }
#detail-command { white-space: pre-wrap; word-break: break-all; background: #f6f6f6; padding: 0.5em; font-size: 0.85em; }
#diag-warnings li { margin: 0.2em 0; } p.note { color: #666; font-size: 0.9em; }
table.sortable, table.trend { border-collapse: collapse; font-size: 0.9em; margin: 0.5em 0 1.5em; }
table.sortable th, table.sortable td, table.trend th, table.trend td { border: 1px solid #ccc; padding: 0.25em 0.6em; }
table.sortable th { cursor: pointer; background: #f3f3f3; } table.sortable tr:hover td { background: #fff6d6; cursor: pointer; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
p.headline { font-size: 1.1em; margin: 0.8em 0; }
#tolerance-stats tbody th { text-align: left; font-weight: 500; }
</style>
<script>@PLOTLY@</script>
</head><body>
<h1>@TITLE@</h1>
<table class="facts">@FACTS@</table>
@BODY@
<script type="application/json" id="hdopt-data">@DATA@</script>
<script>@SCRIPT@</script>
</body></html>
"""

SCRIPT = r"""
(function () {
  const data = JSON.parse(document.getElementById('hdopt-data').textContent);
  window.hdoptData = data;
  const config = {responsive: true, displaylogo: false};
  // each figure's div says data-drawn="yes" once drawn; the WebGL figures below the first screen (data.lazy)
  // are drawn as they come near the view: without a GPU each takes seconds
  function draw(id) {
    const el = document.getElementById(id), fig = data.figures[id];
    if (el.dataset.drawn) return;
    el.dataset.drawn = 'drawing';
    Plotly.newPlot(id, fig.data, fig.layout, config).then(() => {
      if (data.kind === 'optimise' && data.ids[id]) onClick(id);
      el.dataset.drawn = 'yes';
    });
  }
  const near = ('IntersectionObserver' in window) ? new IntersectionObserver(entries => entries.forEach(e => {
    if (e.isIntersecting) { near.unobserve(e.target); draw(e.target.id); }
  }), {rootMargin: '300px'}) : null;
  const lazy = new Set(data.lazy || []);
  for (const id of Object.keys(data.figures)) {
    if (id.startsWith('detail-')) continue;
    if (lazy.has(id) && near) near.observe(document.getElementById(id)); else draw(id);
  }
  window.hdoptDraw = draw;
  function onClick(id) {
    document.getElementById(id).on('plotly_click', ev => {
      const p = ev.points[0];
      showDesign(data.ids[id][p.curveNumber][p.pointNumber]);
    });
  }
  if (data.kind !== 'optimise') return;
  const fmt = v => (typeof v === 'number') ? (Number.isInteger(v) ? String(v) : v.toPrecision(6)) : String(v);
  const analysed = new Set(data.analysed);
  const nVars = data.analyse_keys.length;
  function showDesign(id) {
    const c = data.curves[String(id)];
    const b = data.figures['detail-backlash'], g = data.figures['detail-gap'];
    const role = data.table.rows.filter(r => r.eval_id === id).map(r => r.role).join(', ');
    document.getElementById('detail-id').textContent = 'eval_id ' + id + (role ? ' (' + role + ')' : '');
    const i = data.front.eval_id.indexOf(id);
    const cols = Object.keys(data.front).filter(k => k !== 'eval_id');
    const vals = cols.map(k => k + ' = ' + fmt(data.front[k][i]));
    const command = document.getElementById('detail-command');
    command.hidden = !!c || !(i >= 0);
    if (c) {
      document.getElementById('detail-note').textContent = vals.join(', ');
    } else if (analysed.has(id)) {
      document.getElementById('detail-note').textContent = vals.join(', ') + ': the engine gave no curves for this design';
    } else {
      document.getElementById('detail-note').textContent = vals.join(', ') + '. This page carries the curves of ' +
        data.analysed.length + ' of the ' + data.front.eval_id.length + ' front designs (circled in the scatter ' +
        'matrix); for this one\'s backlash per pair and gap over the path, analyse it (CONFIG: the YAML the run ' +
        'was started with, run.json\'s "config"):';
      command.textContent = 'hdopt analyse CONFIG --out design_' + id + ' ' +
        cols.slice(0, nVars).map((k, j) => '--set ' + data.analyse_keys[j] + '=' + String(data.front[k][i])).join(' ');
    }
    const bd = [Object.assign({}, b.data[0], {x: data.pair_phi, y: c ? c.backlash : []})];
    const gd = [Object.assign({}, g.data[0], {x: c ? (c.gap_phi || data.gap_phi) : [], y: c ? c.gap : []})];
    Plotly.react('detail-backlash', bd, b.layout, config);
    Plotly.react('detail-gap', gd, g.layout, config);
  }
  window.hdoptShowDesign = showDesign;
  // the table of the selected designs, sortable
  const table = document.getElementById('selected');
  const cols = data.table.columns;
  table.innerHTML = '<thead><tr>' + data.table.labels.map(l => '<th>' + l + '</th>').join('') + '</tr></thead><tbody></tbody>';
  const body = table.tBodies[0];
  function fill(rows) {
    body.innerHTML = rows.map(r => '<tr data-id="' + r.eval_id + '">' + cols.map(c =>
      '<td class="' + (typeof r[c] === 'number' ? 'num' : '') + '">' + fmt(r[c]) + '</td>').join('') + '</tr>').join('');
  }
  let rows = data.table.rows.slice(), sortCol = null, dir = 1;
  fill(rows);
  table.tHead.querySelectorAll('th').forEach((th, k) => th.addEventListener('click', () => {
    dir = (sortCol === k) ? -dir : 1; sortCol = k;
    rows.sort((a, b) => (a[cols[k]] > b[cols[k]] ? 1 : a[cols[k]] < b[cols[k]] ? -1 : 0) * dir);
    fill(rows);
  }));
  body.addEventListener('click', ev => {
    const tr = ev.target.closest('tr');
    if (tr) showDesign(Number(tr.dataset.id));
  });
  showDesign(data.first);
})();
"""

