"""The tolerance page: a Monte Carlo over toleranced config keys (tolerance.json, samples.parquet,
backlash_band.csv): the headline's two probabilities (interference, overlap: MODEL.md §11), the summary
metrics' histograms beside their first order normal, the backlash band per tooth pair, the first order
sensitivities as a tornado, the interference margin of each sample against each key, and the statistics
per metric as a table (`tolerance_page`); its HTML body (`tolerance_body`).
"""
from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ...errors import ConfigError
from ...metrics import TOLERANCE_SUMMARY, TORNADO_METRICS, VARIABLE_LABELS, display_unit
from ...metrics import axis_label as label
from .frame import axis, divs, fact, figure_json, read_json, titled

STAT_COLUMNS = ("nominal", "mean", "sd", "sd_linear", "p1", "p5", "p50", "p95", "p99")
STAT_LABELS = ("nominal", "mean", "σ Monte Carlo", "σ first order", "p1", "p5", "p50", "p95", "p99")
RISES, FALLS = "#27ae60", "#c0392b"                      # the metric rises / falls with the key (as the PNG's)
INTERFERES, CLEAR = "#d62728", "#1f77b4"
UNITS = {"um": "µm", "mm": "mm", "deg": "deg", "1": ""}


def _finite(v) -> bool:
    """v is a finite number (not a bool)."""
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
        axis(fig, label(n), row=r, col=c)
        axis(fig, f"density [1/{display_unit(n)}]" if display_unit(n) else "density", row=r, col=c, which="y")
    fig.update_annotations(font_size=12)
    fig.update_layout(height=660, margin=dict(l=60, r=20, t=110, b=50), barmode="overlay",
                      title=dict(text=f"The summary metrics over {len(ok)} valid samples (Monte Carlo) and to first "
                                      "order", y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.07, x=0.0, xanchor="left"))
    return figure_json(fig)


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
    return titled(fig, f"Backlash per tooth pair under the tolerances ({engaged} of {len(band)} pairs engaged in "
                        "some sample)", "tooth pair position φ [deg]", "backlash [µm] (< 0: interference)", 420)


def _tolerance_tornado(summary: dict) -> dict:
    """Each toleranced key's first order share of a metric's spread, |∂m/∂p|·σ, largest on top; green where
    the metric rises with the key, red where it falls."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from ..results import first_order_shares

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
        axis(fig, f"|∂m/∂p|·σ [{display_unit(n)}]" if display_unit(n) else "|∂m/∂p|·σ", row=1, col=c)
        axis(fig, "", row=1, col=c, which="y", categoryorder="array", categoryarray=[r[3] for r in rows])
    fig.update_annotations(font_size=12)
    fig.update_layout(height=max(340, 46 * len(model) + 170), barmode="overlay", margin=dict(l=60, r=20, t=110, b=50),
                      title=dict(text="First order sensitivities: each toleranced key's |∂m/∂p|·σ (largest on top)",
                                 y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.1, x=0.0, xanchor="left"))
    return figure_json(fig)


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
        axis(fig, _key_label(key), row=r, col=c)
        if c == 1:
            axis(fig, label(metric), row=r, col=c, which="y")
    fig.update_annotations(font_size=12)
    fig.update_layout(height=330 * nrows + 150, margin=dict(l=70, r=20, t=120, b=50), hovermode="closest",
                      title=dict(text="Which key drives interference: the interference margin of each sample against "
                                      "each key (r: their correlation)", y=0.98, yanchor="top"),
                      legend=dict(orientation="h", yanchor="bottom", y=1.04 + 0.02 * (nrows == 1), x=0.0,
                                  xanchor="left"))
    return figure_json(fig)


def _stats_rows(summary: dict) -> list[dict]:
    """One row a metric: nominal, Monte Carlo mean, σ and percentiles, first order σ (the summary metrics first)."""
    stats, nominal = summary["metrics"], summary["nominal"]
    order = [n for n in TOLERANCE_SUMMARY if n in stats] + [n for n in stats if n not in TOLERANCE_SUMMARY]
    return [{"metric": n, "label": _label(n), "nominal": nominal.get(n),
             **{k: (stats[n] or {}).get(k) for k in STAT_COLUMNS[1:]}} for n in order]


def _label(name: str) -> str:
    """A metric's label; of a "<metric>@face" (MODEL.md §12), the metric's at the worst section."""
    base, at, where = name.partition("@")
    return f"{label(base)} @ worst section" if at and where == "face" else label(name)


def _face_facts(summary: dict) -> tuple[list, str]:
    """The facts and the headline's sentence of tolerance.json's `face` block (none without one): the two
    probabilities anywhere on the face, with their counts, and how often each section is the worst."""
    f = summary.get("face")
    if not isinstance(f, dict):
        return [], ""
    valid = f.get("probability_samples")

    def share(kind, count):
        p, k = f.get(f"{kind}_probability"), f.get(f"{count}_samples")
        return f"{p:.1%} ({k} of {valid} samples valid at every section)" if _finite(p) else "—"

    def worst(metric):
        counts = (f.get("worst_section") or {}).get(metric) or {}
        return ", ".join(f"z = {z} mm: {c}" for z, c in counts.items()) or "—"

    zs = ", ".join(f"{z:g}" for z in f.get("z_mm", []))
    facts = [("face sections", f"{f.get('sections')} at z = {zs} mm (width {f.get('width_mm'):g} mm)"),
             ("face: interference probability", f"{share('interference', 'interfering')}: least margin over the "
                                                f"sections < {f.get('interference_threshold_um', 0):.4g} µm"),
             ("face: overlap probability", f"{share('overlap', 'overlapping')}: least gap over the sections < "
                                           f"{f.get('overlap_threshold_um', math.nan):.4g} µm"),
             ("face: worst section of the margin", worst("interference_margin_um")),
             ("face: worst section of the least gap", worst("least_gap_um"))]
    if f.get("invalid_rules"):
        facts.append(("face: invalid samples by rule", ", ".join(f"{k}: {v}" for k, v in f["invalid_rules"].items())))
    p = f.get("interference_probability")
    sentence = (f" Anywhere on the face ({f.get('sections')} sections, the same fixed CS): interference probability "
                f"{p:.1%}, overlap probability {f.get('overlap_probability', math.nan):.1%}." if _finite(p) else "")
    return facts, sentence


def _stats_table(table: dict) -> str:
    """The statistics per metric as an HTML table."""
    def cell(v):
        return f"<td class='num'>{html.escape(fact(float(v)) if _finite(v) else '—')}</td>"

    head = "".join(f"<th>{html.escape(x)}</th>" for x in ("metric", *table["labels"]))
    body = "".join("<tr><th>" + html.escape(r["label"]) + "</th>" + "".join(cell(r[c]) for c in table["columns"])
                   + "</tr>" for r in table["rows"])
    return f"<table class='trend' id='tolerance-stats'><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def tolerance_page(folder: Path, progress) -> dict:
    """The tolerance page's data from the folder."""
    summary = read_json(folder / "tolerance.json")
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
    face_facts, face_sentence = _face_facts(summary)
    facts[6:6] = face_facts
    headline += face_sentence
    rows = _stats_rows(summary)
    return {"kind": "tolerance", "title": f"hdopt tolerance — {folder.name}", "facts": facts, "figures": figures,
            "headline": headline,
            "tolerance": {"samples": n, "valid_samples": valid, "seed": summary.get("seed"), "cs_source": cs.get("source"),
                          **{name: v for kind, count, _ in PROBABILITIES for name, v in
                             zip((f"{kind}_probability", f"{kind}_threshold_um", f"{count}_samples"), probs[kind])}},
            "band": None if band is None else {c: band[c].tolist() for c in band.columns},
            "table": {"columns": list(STAT_COLUMNS), "labels": list(STAT_LABELS), "rows": rows}}


def tolerance_body(p: dict) -> str:
    """The tolerance page's HTML body: the headline, the four figures, the statistics per metric."""
    return (f"<p class='headline'>{html.escape(p['headline'])}</p>"
            + divs(p, ["tol-histograms", "tol-band", "tol-tornado", "tol-scatter"])
            + "<h2>Statistics per metric</h2><p>Monte Carlo over the valid samples (σ: their standard deviation, "
              "p1 … p99: their percentiles) beside the first order σ (exact derivatives at the nominal design, the CS "
              "held).</p>" + _stats_table(p["table"]))
