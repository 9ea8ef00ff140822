"""The shared frame of every report page: which folder is of which kind (`folder_kind`, `report_kind`), the
helpers the pages build their figures with (`figure_json`: a plotly figure as plain JSON; `axis`, `titled`:
axis titles, a one-panel figure's layout), the JSON data block (`clean`: NaN as null, numpy as plain
numbers), the facts table's values (`fact`), the figure divs (`divs`), and the page itself: the HTML
skeleton (`TEMPLATE`), the script that draws the figures and, for a front, the design clicked (`SCRIPT`),
and `render`, which fills the skeleton with one page. It imports no page: the registry of pages is the
package's (`io.report.PAGES`).
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from ...errors import ConfigError

KINDS = ("optimise", "analyse", "study", "tolerance")
REPORT = "report.html"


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


def read_json(path: Path) -> dict:
    """A JSON file of the folder; ConfigError (its name, its path, why) where it is unreadable."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(path.name, str(path), f"unreadable ({exc})") from None


def clean(v):
    """JSON-ready: NaN and infinities as null, numpy scalars and arrays as plain numbers and lists."""
    if isinstance(v, dict):
        return {str(k): clean(x) for k, x in v.items()}
    if isinstance(v, np.ndarray) and v.dtype.kind == "f" and v.ndim == 1:
        return [x if math.isfinite(x) else None for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        if all(type(x) is float for x in v):
            return [x if math.isfinite(x) else None for x in v]
        return [clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return clean(v.tolist())
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def figure_json(fig) -> dict:
    """A plotly figure as the page draws it: {data, layout}, plain JSON."""
    import plotly.io as pio

    return json.loads(pio.to_json(fig, validate=True))


def axis(fig, title: str, row=None, col=None, which="x", **kw):
    """An axis title (and **kw) on the x (or y: which) axes of fig, of one subplot where row and col say."""
    getattr(fig, f"update_{which}axes")(title_text=title, row=row, col=col, automargin=True, **kw)


def titled(fig, title: str, x: str, y: str, height: int = 380) -> dict:
    """A one-panel figure with its axis titles (units in them), its title and its legend inside, as JSON."""
    axis(fig, x)
    axis(fig, y, which="y")
    fig.update_layout(height=height, margin=dict(l=70, r=20, t=40, b=50), legend=dict(x=0.01, y=0.99),
                      title_text=title)
    return figure_json(fig)


def fact(v) -> str:
    """A value of the facts table as text: a float to 6 significant digits, None and NaN as a dash."""
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else "—"
    return "—" if v is None else str(v)


def divs(page, ids) -> str:
    """The divs the page draws its figures of ids into (those it has)."""
    return "".join(f"<div class='fig' id='{i}'></div>" for i in ids if i in page["figures"])


def render(page: dict, body: str) -> str:
    """The page's HTML: the skeleton with its title, its facts table, its body (the page kind's figure divs
    and tables), its data as the JSON block, plotly.js and the drawing script."""
    import plotly.offline

    data = json.dumps(clean(page), separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    facts = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(fact(v))}</td></tr>"
                    for k, v in page["facts"])
    return (TEMPLATE.replace("@TITLE@", html.escape(page["title"])).replace("@FACTS@", facts)
            .replace("@BODY@", body).replace("@DATA@", data)
            .replace("@PLOTLY@", plotly.offline.get_plotlyjs()).replace("@SCRIPT@", SCRIPT))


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

