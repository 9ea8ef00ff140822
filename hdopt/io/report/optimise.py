"""The optimise page: a Pareto front (pareto.csv, run.json, selected.json, representatives.csv), and the parts
of it that keep it light however large the front, and its front diagnostics (MODEL.md §8) as figures.

- `optimise_page`: the page's data: the scatter matrix of the objectives, the 3-D view, the parallel
  coordinates, the hypervolume per generation, the diagnostics' figures, the detail panel's two figures
  (filled by the page's script with the design clicked), the table of the selected designs, and each
  carried design's backlash per tooth pair and gap over the path (`_front_curves`, the batched engine on
  the run's config); `optimise_body`: its HTML body.
- `spread_rows`: the front rows a heavy part of the page carries (the per-design curves, the parallel
  coordinates' lines): every row up to a cap; past it, the marked designs and, for each objective, the
  designs at evenly spaced ranks of it (its least and its largest included), as many as the cap holds.
- `diagnostics_figures`: the Spearman matrix as an annotated heatmap (diverging, -1 to 1) and each
  variable's shares at its bounds as bars; `diagnostics_html`: the summary and the warnings as text.
"""
from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ...errors import ConfigError
from ...metrics import VARIABLE_LABELS
from ...metrics import axis_label as label
from .frame import divs, figure_json, read_json, titled

CURVES_CAP = 400               # designs whose backlash and gap curves the page carries
LINES_CAP = 1000               # lines of the parallel coordinates (WebGL: 2,000 take ~5 s without a GPU, 1,000 ~3-4)
CURVE_DECIMALS = 4                   # um and deg: 0.1 nm, 1e-4 deg
SYMBOLS = {"knee": "star", "asf": "diamond", "representative": "square"}
MARK_COLOURS = {"knee": "#d62728", "asf": "#ff7f0e", "representative": "#2ca02c"}


def spread_rows(F: np.ndarray, keep, cap: int) -> np.ndarray:
    """Sorted rows of F (n, k): all of them where n <= cap; else the rows keep (the first cap of them) and,
    for each objective, the rows at m evenly spaced ranks of it, m as large as fits in cap."""
    F = np.asarray(F, dtype=float).reshape(len(F), -1)
    n = len(F)
    if n <= cap:
        return np.arange(n)
    keep = np.asarray(list(dict.fromkeys(int(i) for i in keep))[:cap], dtype=int)
    order = np.argsort(F, axis=0, kind="stable")

    def rows(m: int) -> np.ndarray:
        pos = np.round(np.linspace(0, n - 1, m)).astype(int)
        return np.unique(np.concatenate([keep, order[pos].ravel()]))

    lo, hi = 2, n                          # bisection: the count grows with m (by steps, not strictly)
    if len(rows(lo)) > cap:
        return np.unique(keep)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if len(rows(mid)) <= cap else (lo, mid)
    return rows(lo)


def diagnostics_figures(d: dict, names: list[str], senses: dict) -> dict:
    """{"diag-spearman": heatmap, "diag-bounds": bars} of run.json's front_diagnostics (as plotly JSON
    through `frame.figure_json`), the heatmap left out where no correlation is defined."""
    import plotly.graph_objects as go

    figures = {}
    rho = [[d["spearman"].get(a, {}).get(b) for b in names] for a in names]
    if any(v is not None for row in rho for v in row):
        labels = [label(n, senses.get(n)) for n in names]
        text = [["undefined" if v is None else f"{v:.3f}" for v in row] for row in rho]
        hm = go.Figure(go.Heatmap(z=rho, x=labels, y=labels, zmin=-1.0, zmax=1.0, zmid=0.0, colorscale="RdBu",
                                  reversescale=True, text=text, texttemplate="%{text}", textfont=dict(size=13),
                                  colorbar=dict(title=dict(text="ρ")), hoverongaps=False,
                                  hovertemplate="%{y}<br>%{x}<br>Spearman ρ = %{z:.4f}<extra></extra>"))
        hm.update_yaxes(autorange="reversed", automargin=True)
        hm.update_xaxes(automargin=True, tickangle=-30)
        hm.update_layout(height=max(320, 90 * len(names) + 160), margin=dict(l=70, r=20, t=50, b=60),
                         title_text=f"Spearman rank correlations on the front ({d.get('designs', '?')} designs)")
        figures["diag-spearman"] = hm
    shares = d.get("at_bounds") or {}
    if shares:
        variables = list(shares)
        bars = go.Figure()
        for side, colour in (("lower", "#1f77b4"), ("upper", "#ff7f0e")):
            y = [None if shares[v][side] is None else 100.0 * shares[v][side] for v in variables]
            bars.add_trace(go.Bar(x=[label(v) for v in variables], y=y, name=f"at the {side} bound",
                                  marker_color=colour, text=[None if v is None else f"{v:.0f} %" for v in y],
                                  textposition="outside",
                                  hovertemplate="%{x}: %{y:.1f} % of the front at the " + side + " bound<extra></extra>"))
        limit = 100.0 * (d.get("thresholds") or {}).get("bound_share", 0.25)
        bars.add_hline(y=limit, line=dict(color="#c0392b", dash="dot", width=1.5),
                       annotation_text=f"warned above {limit:.0f} %", annotation_position="top right")
        band = 100.0 * (d.get("thresholds") or {}).get("bound_band_of_width", 0.02)
        bars.update_yaxes(title_text=f"share of the front within {band:g} % of the box width [%]", range=[0, 110],
                          automargin=True)
        bars.update_layout(height=max(320, 90 * len(names) + 160), barmode="group", margin=dict(l=70, r=20, t=50, b=60),
                           title_text="Front designs at a bound of the box", legend=dict(x=0.01, y=0.99))
        figures["diag-bounds"] = bars
    return figures


def diagnostics_html(d: dict | None, why_missing: str | None = None) -> str:
    """The summary line and the warnings of the front diagnostics, as HTML (escaped)."""
    if not d:
        return f"<p id='diag-summary'>Front diagnostics: {html.escape(why_missing or 'not available')}.</p>"
    out = f"<p id='diag-summary'>{html.escape(d.get('summary') or '')}</p>"
    warnings = d.get("warnings") or []
    if not warnings:
        return out + "<p id='diag-trade'>No warning: no two objectives beyond |ρ| 0.95, no variable held at a bound.</p>"
    return out + "<ul id='diag-warnings'>" + "".join(f"<li>{html.escape(w)}</li>" for w in warnings) + "</ul>"


def _front_curves(obj, front: pd.DataFrame, ids: np.ndarray, of: int, progress) -> tuple[str, dict, list | None]:
    """(CS profile, {eval_id: {backlash, gap[, gap_phi]}} (um, deg), the gap's poses where every design has the
    same, else None) of the designs of front (their ids), from the batched engine on the run's config
    (Objectives obj), against the CS profile its objectives read; `of`: the front's size, for the message."""
    from ...engine.batch import CHUNK, drive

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

    errors = drive(obj.numerics, designs, CHUNK, [None] * len(designs), lambda res: res.curves, put,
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
    """The hover text of a front point: its eval_id, variables and objectives (the trace's customdata)."""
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


@dataclass(frozen=True)
class _Front:
    """The front as the page's figures draw it: its rows, their ids, the objectives and variables, the
    marked rows by role, the colouring objective, each row's hover data and the hover text."""
    front: pd.DataFrame
    ids: np.ndarray
    names: list
    variables: list
    marks: dict
    colour_by: str
    custom: np.ndarray
    hover: str


def _read_run(folder: Path) -> tuple[dict, pd.DataFrame, dict | None, pd.DataFrame | None]:
    """(run.json, pareto.csv, selected.json or None, representatives.csv or None) of the folder."""
    run = read_json(folder / "run.json")
    front = pd.read_csv(folder / "pareto.csv")
    selected = read_json(folder / "selected.json") if (folder / "selected.json").exists() else None
    reps = pd.read_csv(folder / "representatives.csv") if (folder / "representatives.csv").exists() else None
    return run, front, selected, reps


def _matrix_figure(v: _Front, with_curves: np.ndarray, some: bool) -> tuple[dict, list]:
    """The scatter matrix of the objectives (WebGL: thousands of points), the marked designs on top; the ids
    of each trace's points."""
    import plotly.graph_objects as go

    front, names, colour_by, k = v.front, v.names, v.colour_by, len(v.names)
    mat = go.Figure()
    trace_ids = []
    dims_of = lambda r: [dict(label=label(n), values=front[n].to_numpy()[r]) for n in names]  # noqa: E731
    circled = [("with curves", with_curves.tolist())] if some else []
    for role, rows in [("front", list(range(len(front)))), *circled, *v.marks.items()]:
        if not rows:
            continue
        r = np.asarray(rows)
        marker = (dict(size=4, color=front[colour_by].to_numpy()[r], colorscale="Viridis", showscale=True,
                       colorbar=dict(title=dict(text=label(colour_by)), len=0.6)) if role == "front"
                  else dict(size=7, symbol="circle-open", color="#333333", line=dict(width=1)) if role == "with curves"
                  else dict(size=12, symbol=SYMBOLS[role], color=MARK_COLOURS[role], line=dict(width=1, color="black")))
        mat.add_trace(go.Splom(dimensions=dims_of(r), marker=marker, customdata=v.custom[r], hovertemplate=v.hover,
                               name=role, showupperhalf=False, diagonal=dict(visible=False)))
        trace_ids.append(v.ids[r].tolist())
    click = (f"click a circled one for its backlash: the page carries the curves of {len(with_curves)}" if some
             else "click one for its backlash")
    mat.update_layout(height=230 * (k - 1) + 140, margin=dict(l=70, r=20, t=90, b=60), hovermode="closest",
                      dragmode="select", title=dict(text=f"Pareto front: {len(front)} designs ({click})",
                                                    y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.0, x=0.0, xanchor="left"))
    return figure_json(mat), trace_ids


def _figure_3d(v: _Front) -> tuple[dict, list]:
    """The 3-D scatter: the first three objectives, coloured by the fourth; the ids of each trace's points."""
    import plotly.graph_objects as go

    front, names, colour_by = v.front, v.names, v.colour_by
    s3 = go.Figure()
    ids3 = []
    for role, rows in [("front", list(range(len(front)))), *v.marks.items()]:
        if not rows:
            continue
        r = np.asarray(rows)
        marker = (dict(size=3, color=front[colour_by].to_numpy()[r], colorscale="Viridis",
                       colorbar=dict(title=dict(text=label(colour_by)))) if role == "front"
                  else dict(size=8, symbol={"knee": "diamond", "asf": "square", "representative": "circle"}[role],
                            color=MARK_COLOURS[role]))
        s3.add_trace(go.Scatter3d(x=front[names[0]].to_numpy()[r], y=front[names[1]].to_numpy()[r],
                                  z=front[names[2]].to_numpy()[r], mode="markers", marker=marker, name=role,
                                  customdata=v.custom[r], hovertemplate=v.hover))
        ids3.append(v.ids[r].tolist())
    s3.update_layout(height=560, margin=dict(l=0, r=0, t=40, b=0), title_text="The front in 3-D",
                     legend=dict(x=0.0, y=1.0),
                     scene=dict(xaxis_title=label(names[0]), yaxis_title=label(names[1]),
                                zaxis_title=label(names[2])))
    return figure_json(s3), ids3


def _parallel_figure(v: _Front, lines: np.ndarray) -> dict:
    """Parallel coordinates over the variables and the objectives (drag along an axis to brush) of the rows
    lines: past LINES_CAP designs an even spread of them (WebGL lines: their cost grows with their number)."""
    import plotly.graph_objects as go

    front, colour_by = v.front, v.colour_by
    dims = [dict(label=label(c), values=front[c].to_numpy()[lines], range=[float(front[c].min()), float(front[c].max())])
            for c in (*v.variables, *v.names)]
    pc = go.Figure(go.Parcoords(dimensions=dims, line=dict(color=front[colour_by].to_numpy()[lines], colorscale="Viridis",
                                                           showscale=True, colorbar=dict(title=dict(text=label(colour_by))))))
    which = ("" if len(lines) == len(front) else
             f": {len(lines)} of the {len(front)} designs, the marked ones and an even spread over each objective")
    pc.update_layout(height=420, margin=dict(l=80, r=80, t=70, b=30),
                     title_text=f"Variables and objectives{which} (drag along an axis to brush)")
    return figure_json(pc)


def _hypervolume_figure(run: dict) -> dict:
    """The hypervolume per generation (run.json's)."""
    import plotly.graph_objects as go

    per_gen = (run.get("hypervolume") or {}).get("per_generation") or []
    hv = go.Figure(go.Scatter(x=[g["generation"] for g in per_gen], y=[g["hv"] for g in per_gen], mode="lines+markers",
                              name="hypervolume", hovertemplate="generation %{x}<br>HV %{y:.5f}<extra></extra>"))
    hv.update_layout(showlegend=False)
    return titled(hv, "Hypervolume per generation", "generation", "hypervolume (normalised objectives)", 320)


def _detail_figures(run: dict, prof: str) -> tuple[list, dict]:
    """(the tooth pairs' positions φ [deg], the detail panel's two empty figures: the page's script fills them
    with the design clicked)."""
    import plotly.graph_objects as go

    pair_phi = [j * 360.0 / int(run["config"]["gear"]["z_flexspline"]) for j in
                range(int(run["config"]["gear"]["z_flexspline"]) // 4 + 1)]
    det_b = go.Figure(go.Bar(x=pair_phi, y=[None] * len(pair_phi), name="backlash",
                             hovertemplate="φ %{x:.2f}°<br>backlash %{y:.3f} µm<extra></extra>"))
    det_g = go.Figure(go.Scatter(x=[], y=[], mode="lines", name="gap",
                                 hovertemplate="φ %{x:.2f}°<br>gap %{y:.4f} µm<extra></extra>"))
    return pair_phi, {"detail-backlash": titled(det_b, "Backlash per tooth pair", "tooth pair position φ [deg]",
                                                f"backlash ({prof} CS) [µm]", 300),
                      "detail-gap": titled(det_g, "Gap over the path", "pose φ [deg]",
                                           f"gap of the right flank ({prof} CS) [µm]", 300)}


def _table(v: _Front) -> dict:
    """The table of the selected designs: one row a marked design, its role, eval_id, variables and objectives."""
    front, variables, names = v.front, v.variables, v.names
    table_rows = []
    for role, rows in v.marks.items():
        for r in rows:
            table_rows.append({"role": role, "eval_id": int(v.ids[r]), **{x: float(front[x].iloc[r]) for x in variables},
                               **{n: float(front[n].iloc[r]) for n in names}})
    return {"columns": ["role", "eval_id", *variables, *names],
            "labels": ["role", "eval_id", *(label(c) for c in (*variables, *names))], "rows": table_rows}


def _facts(run: dict, front: pd.DataFrame, with_curves: np.ndarray, some: bool) -> list:
    """The facts table: the run's evaluations, front size, algorithm, seed, hypervolume, wall time."""
    hv_final = (run.get("hypervolume") or {}).get("final")
    facts = [("evaluations", run.get("evaluations")), ("front designs", len(front)), ("algorithm", run.get("algorithm")),
             ("seed", run.get("seed")), ("hypervolume", hv_final), ("wall time [s]", run.get("wall_time_s"))]
    if some:
        facts.append(("designs with their curves in this page", f"{len(with_curves)} (the marked ones and an even "
                                                                 "spread over each objective; circled)"))
    return facts


def optimise_page(folder: Path, progress, diagnose=None) -> dict:
    """The optimise page's data from the folder; diagnose(run, front): the front diagnostics where run.json
    has none."""
    from ...config import load_config
    from ...problem.objectives import Objectives

    run, front, selected, reps = _read_run(folder)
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
    v = _Front(front, ids, names, variables, marks, names[3] if len(names) > 3 else names[-1],
               np.c_[ids, front[variables].to_numpy(), front[names].to_numpy()], _hover(names, variables))
    some = len(with_curves) < len(front)            # the curves of some designs only: those circled
    figures, ids_of = {}, {}
    figures["front-matrix"], ids_of["front-matrix"] = _matrix_figure(v, with_curves, some)
    if len(names) >= 3:
        figures["front-3d"], ids_of["front-3d"] = _figure_3d(v)
    figures["parallel"] = _parallel_figure(v, spread_rows(F, [*marked, *with_curves], LINES_CAP))
    figures["hypervolume"] = _hypervolume_figure(run)
    if diag:                        # the front diagnostics: the rank correlations, the shares at the bounds
        figures.update({key: figure_json(f) for key, f in diagnostics_figures(diag, names, dict(zip(names, senses))).items()})
    pair_phi, detail = _detail_figures(run, prof)
    figures.update(detail)
    keys = {name: key for name, (key, _) in obj.cfg.variables().items()}
    return {"kind": "optimise", "title": f"hdopt optimise — {folder.name}", "facts": _facts(run, front, with_curves, some),
            "figures": figures, "ids": ids_of, "curves": curves, "gap_phi": gap_phi, "analysed": ids[with_curves].tolist(),
            "analyse_keys": [keys.get(x, x) for x in variables],
            "diagnostics": diag, "diagnostics_source": diag_source, "lazy": ["front-3d", "parallel"],
            "pair_phi": pair_phi, "first": int(ids[first]), "cs_profile": prof, "table": _table(v),
            "front": {"eval_id": ids.tolist(), **{c: front[c].tolist() for c in (*variables, *names)}},
            "refined": int((ids < 0).sum()),
            "senses": dict(zip(names, senses))}


def optimise_body(p: dict) -> str:
    """The optimise page's HTML body: the scatter matrix beside the detail panel, the front diagnostics, the
    3-D view, the parallel coordinates, the hypervolume and the table of the selected designs."""
    return ("<div class='row'><div class='main'>" + divs(p, ["front-matrix"]) + "</div>"
            "<div class='side' id='detail'><h2>Design <span id='detail-id'>—</span></h2>"
            "<p id='detail-note'>Click a design in the scatter matrix, the 3-D view or the table (negative eval_id: a "
            "point the gradient refinement added).</p><pre id='detail-command' hidden></pre>"
            + divs(p, ["detail-backlash", "detail-gap"]) + "</div></div>"
            + "<h2>Front diagnostics</h2><div id='diagnostics'>"
            + diagnostics_html(p["diagnostics"], p["diagnostics_source"])
            + (f"<p class='note'>({html.escape(p['diagnostics_source'])})</p>" if p["diagnostics"]
               and p["diagnostics_source"] != "run.json" else "")
            + "<div class='row'><div class='half'>" + divs(p, ["diag-spearman"]) + "</div><div class='half'>"
            + divs(p, ["diag-bounds"]) + "</div></div></div>"
            + divs(p, ["front-3d", "parallel", "hypervolume"])
            + "<h2>Selected designs</h2><p>The knee, the ASF choice and the representatives (click a header to sort, "
              "a row to show the design).</p><table id='selected' class='sortable'></table>")
