"""The optimise page however large the front (issue 26): a synthetic folder of 6,000 front designs gives a page
of at most 15 MB whose first screen draws within 15 s in headless Chromium; it carries the curves of the
marked designs and an even spread only, and a click on another design says how to get its curves. The front
diagnostics (MODEL.md §8) on the page: run.json's, or computed for a run.json that has none; the Spearman
heatmap and the shares at the bounds drawn, the warnings as text."""
from __future__ import annotations

import json
import re
import shlex
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from browser import browser_page, embedded, values
from conftest import REPO
from typer.testing import CliRunner

import hdopt
from hdopt.cli import app
from hdopt.io.report.optimise import CURVES_CAP, LINES_CAP, spread_rows
from hdopt.optimise.diagnostics import front_diagnostics

CONFIG = REPO / "configs" / "seed_pareto.yaml"
FAST = ["analysis.pose_samples=361", "analysis.flank_samples=121", "analysis.gap_flank_samples=81",
        "analysis.gap_pose_samples=91"]
N = 6000
MAX_MB, MAX_LOAD_S = 15.0, 15.0


def cli(*args):
    r = CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.output





def synthetic_front(folder: Path, n: int = N, seed: int = 0) -> dict:
    """The files `hdopt report` reads of an optimise folder, made directly: n front designs in the box of
    seed_pareto.yaml (40 % of them with rho_a at its lower bound), the objectives of its config with values
    of known rank correlation (the second a monotone function of the first: rho 1; the others independent),
    the knee, the ASF choice and four representatives; run.json without front_diagnostics (as an hdopt
    before them wrote it). Returns what was made."""
    folder.mkdir(parents=True)
    cfg = hdopt.load_config(CONFIG, FAST)
    obj = hdopt.Objectives(cfg)
    names, senses, box = list(obj.names), list(obj.senses), dict(zip(obj.variables, obj.bounds))
    rng = np.random.default_rng(seed)
    lo, hi = np.array(list(box.values()), dtype=float).T
    X = lo + rng.random((n, len(lo))) * (hi - lo)
    X[: int(0.4 * n), 0] = lo[0]
    a = rng.random(n)
    F = np.c_[a, 2.0 + a ** 3, rng.random((n, len(names) - 2))]
    front = pd.DataFrame({"eval_id": np.arange(10, 10 + n), "generation": rng.integers(1, 50, n),
                          **{v: X[:, j] for j, v in enumerate(box)}, "valid": True, "feasible": True, "status": "ok",
                          **{m: F[:, j] for j, m in enumerate(names)}, "source": "optimiser"})
    front.to_csv(folder / "pareto.csv", index=False, float_format="%.12g")
    knee, asf, reps = 17, 4242, [5, 1234, 3000, 5999]
    (folder / "selected.json").write_text(json.dumps({
        "objectives": names, "knee": {"pareto_row": knee, "eval_id": int(front.eval_id[knee])},
        "asf": {"pareto_row": asf, "eval_id": int(front.eval_id[asf])}}))
    pd.DataFrame({"pareto_row": [knee, asf, *reps], "role": ["knee", "asf", *["spread"] * len(reps)]}).to_csv(
        folder / "representatives.csv", index=False)
    (folder / "run.json").write_text(json.dumps({
        "command": "hdopt optimise", "config": cfg.as_dict(), "objectives": names, "senses": senses,
        "variables": {v: list(b) for v, b in box.items()}, "evaluations": 2 * n, "algorithm": "nsga2", "seed": 1,
        "wall_time_s": 1.0, "front_size": n,
        "hypervolume": {"final": 0.5, "per_generation": [{"generation": g, "hv": 0.1 * g} for g in range(1, 6)]}}))
    return {"names": names, "senses": senses, "box": box, "front": front, "marked": [knee, asf, *reps]}


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    folder = tmp_path_factory.mktemp("large") / "front"
    made = synthetic_front(folder)
    t = time.perf_counter()
    code, out = cli("report", folder)
    made["build_s"] = time.perf_counter() - t
    assert code == 0, out
    return folder, made


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """A small optimisation (its run.json holds the diagnostics) and the page `optimise` wrote of it."""
    out = tmp_path_factory.mktemp("small") / "run"
    code, text = cli("optimise", CONFIG, "--out", out, "--no-figures",
                     *[a for o in ("optimise.pop_size=12", "optimise.generations=4", *FAST) for a in ("--set", o)])
    assert code == 0 and "report.html" in text, text
    return out


def test_the_page_of_a_large_front_is_light_and_carries_some_curves(large):
    folder, made = large
    path = folder / "report.html"
    size_mb = path.stat().st_size / 1e6
    print(f"\n{N} front designs: report.html {size_mb:.2f} MB, built in {made['build_s']:.1f} s")
    assert size_mb <= MAX_MB
    data = embedded(path)
    front = made["front"]
    ids = front["eval_id"].tolist()
    assert data["front"]["eval_id"] == ids                                 # every design is on the page
    analysed = data["analysed"]
    assert len(analysed) <= CURVES_CAP and set(data["curves"]) <= {str(i) for i in analysed}
    assert len(data["curves"]) > 0.9 * len(analysed)                      # the box's designs are valid teeth
    for row in made["marked"]:                                            # the marked designs have theirs
        assert str(ids[row]) in data["curves"]
    for name in made["names"]:                                            # and so do each objective's extremes
        assert str(ids[int(front[name].idxmin())]) in data["curves"]
        assert str(ids[int(front[name].idxmax())]) in data["curves"]
    assert len(data["gap_phi"]) > 20 and all("gap_phi" not in c for c in data["curves"].values())   # one pose grid
    circled = [t for t in data["figures"]["front-matrix"]["data"] if t["name"] == "with curves"]
    assert len(circled) == 1
    lines = values(data["figures"]["parallel"]["data"][0]["dimensions"][0]["values"])
    said = re.search(rf"(\d+) of the {N} designs", data["figures"]["parallel"]["layout"]["title"]["text"])
    assert 0.9 * LINES_CAP <= len(lines) == int(said.group(1)) <= LINES_CAP


def test_a_large_fronts_diagnostics_are_computed_when_run_json_has_none(large):
    folder, made = large
    data = embedded(folder / "report.html")
    d = data["diagnostics"]
    front, names = made["front"], made["names"]
    want = front_diagnostics(front[names].to_numpy(), names, front[list(made["box"])].to_numpy(), made["box"],
                             made["senses"])
    assert d["warnings"] == want["warnings"] and d["effective_dimension"] == want["effective_dimension"]
    assert data["diagnostics_source"].startswith("computed from pareto.csv")
    assert d["spearman"][names[0]][names[1]] == pytest.approx(1.0)
    assert any(w.startswith(f"{names[0]} and {names[1]} rank the front alike") for w in d["warnings"])
    v, (lo, hi) = next(iter(made["box"].items()))               # 40 % at it, and the others within 2 %
    share = float(np.mean(front[v] <= lo + 0.02 * (hi - lo)))
    assert d["at_bounds"][v]["lower"] == pytest.approx(share) and share > 0.4
    hm = data["figures"]["diag-spearman"]["data"][0]
    assert hm["type"] == "heatmap" and hm["zmin"] == -1 and hm["zmax"] == 1
    assert np.allclose(np.array(hm["z"], dtype=float), [[d["spearman"][a][b] for b in names] for a in names])
    text = (folder / "report.html").read_text(encoding="utf-8")
    assert "computed from pareto.csv and run.json&#x27;s config" in text


def test_spread_rows_keep_the_marked_and_fill_the_cap_evenly():
    rng = np.random.default_rng(1)
    F = rng.random((5000, 3))
    rows = spread_rows(F, [7, 4999], 300)
    assert 280 <= len(rows) <= 300 and {7, 4999} <= set(rows.tolist())
    assert np.all(np.diff(rows) > 0)
    for j in range(3):
        ranks = np.argsort(np.argsort(F[:, j]))[rows]                     # the picks span each objective's ranks
        assert ranks.min() == 0 and ranks.max() == 4999
        assert np.max(np.diff(np.sort(ranks))) < 3 * 5000 / 100
    assert spread_rows(F[:50], [3], 300).tolist() == list(range(50))


def test_the_command_for_a_design_without_curves_gives_that_design(large):
    """The page's message for a design it has no curves of: `hdopt analyse CONFIG --set key=value ...` whose
    values are that design's."""
    folder, _ = large
    data = embedded(folder / "report.html")
    run = json.loads((folder / "run.json").read_text())
    obj = hdopt.Objectives(hdopt.load_config(run["config"]))
    row = next(i for i, e in enumerate(data["front"]["eval_id"]) if e not in set(data["analysed"]))
    with browser_page() as (page, errors):
        page.goto((folder / "report.html").as_uri())
        page.wait_for_function("window.hdoptData !== undefined", timeout=120_000)
        eid = data["front"]["eval_id"][row]
        page.evaluate(f"window.hdoptShowDesign({eid})")
        note = page.text_content("#detail-note")
        command = page.text_content("#detail-command")
        assert page.evaluate("document.getElementById('detail-command').hidden") is False
        assert f"carries the curves of {len(data['analysed'])} of the {N} front designs" in note
        assert page.evaluate("document.getElementById('detail-backlash').data[0].y.length") == 0
        assert errors == []
    args = shlex.split(command)
    assert args[:3] == ["hdopt", "analyse", "CONFIG"]
    sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
    cfg = hdopt.load_config(run["config"], sets)
    front = pd.read_csv(folder / "pareto.csv")                            # the numbers the page shows
    assert cfg.design() == obj.design([front[v].iloc[row] for v in obj.variables])


def test_in_a_browser_the_large_page_loads_within_15_s_and_every_plot_draws(large, tmp_path):
    folder, _ = large
    data = embedded(folder / "report.html")
    with browser_page() as (page, errors):
        t0 = time.perf_counter()
        page.goto((folder / "report.html").as_uri(), timeout=120_000)
        eager = [f for f in data["figures"] if not f.startswith("detail-") and f not in data["lazy"]]
        page.wait_for_function(f"{json.dumps(eager)}.every(id => document.getElementById(id).dataset.drawn === 'yes')",
                               timeout=120_000, polling=50)
        first = time.perf_counter() - t0
        assert data["lazy"] and not set(data["lazy"]) & set(eager)
        for fid in data["lazy"]:                                 # WebGL below the first screen: not yet drawn
            assert page.evaluate(f"document.getElementById('{fid}').dataset.drawn") is None, fid
        for fid in data["lazy"]:                                 # but on the way down
            page.locator(f"#{fid}").scroll_into_view_if_needed()
            page.wait_for_function(f"document.getElementById('{fid}').dataset.drawn === 'yes'", timeout=120_000,
                                   polling=50)
        every = time.perf_counter() - t0
        print(f"\n{N} front designs: first screen drawn in {first:.1f} s, every plot (scrolled through) in {every:.1f} s")
        assert first <= MAX_LOAD_S
        for fid in data["figures"]:
            n = page.evaluate(f"""() => {{ const el = document.getElementById('{fid}');
                return el.querySelectorAll('svg.main-svg *').length + el.querySelectorAll('canvas').length; }}""")
            assert n > 20, fid
        # a click on a circled design (one with curves; the one farthest from any other in the first panel, so
        # that the pointer finds it) shows them
        at = page.evaluate("""() => {
            window.scrollTo(0, 0);
            const gd = document.getElementById('front-matrix'), L = gd._fullLayout, r = gd.getBoundingClientRect();
            const xy = (t, i) => [L.xaxis.l2p(t.dimensions[0].values[i]), L.yaxis2.l2p(t.dimensions[1].values[i])];
            const all = gd._fullData[0], c = gd._fullData.find(t => t.name === 'with curves');
            const pts = Array.from(all.dimensions[0].values, (_, i) => xy(all, i));
            let best = -1, at = null;
            for (let i = 0; i < c.dimensions[0].values.length; i++) {
                const [x, y] = xy(c, i);
                let d = Infinity;
                for (const [u, v] of pts) { const e = Math.hypot(u - x, v - y); if (e > 0 && e < d) d = e; }
                if (d > best) { best = d; at = {x: r.left + L.xaxis._offset + x, y: r.top + L.yaxis2._offset + y}; }
            }
            return at;
        }""")
        page.mouse.move(at["x"], at["y"])
        page.wait_for_selector("#front-matrix .hoverlayer .hovertext", timeout=10_000)
        eid = int(re.search(r"eval_id (\d+)", page.text_content("#front-matrix .hoverlayer .hovertext")).group(1))
        page.mouse.click(at["x"], at["y"])
        page.wait_for_function(f"document.getElementById('detail-id').textContent.startsWith('eval_id {eid}')",
                               timeout=10_000)
        shown = page.evaluate("document.getElementById('detail-backlash').data[0].y")
        assert str(eid) in data["curves"]
        assert shown == data["curves"][str(eid)]["backlash"] and sum(v is not None for v in shown) > 5
        assert page.evaluate("document.getElementById('detail-gap').data[0].x") == data["gap_phi"]
        assert page.evaluate("document.getElementById('detail-command').hidden") is True
        (tmp_path / "large.png").write_bytes(page.screenshot())
        assert errors == []


def test_the_page_shows_run_jsons_diagnostics(small_run):
    run = json.loads((small_run / "run.json").read_text())
    data = embedded(small_run / "report.html")
    d = run["front_diagnostics"]
    assert data["diagnostics"] == d and data["diagnostics_source"] == "run.json"
    names = run["objectives"]
    hm = data["figures"]["diag-spearman"]["data"][0]
    z = np.array([[np.nan if v is None else v for v in row] for row in hm["z"]], dtype=float)
    want = np.array([[np.nan if d["spearman"][a][b] is None else d["spearman"][a][b] for b in names] for a in names])
    assert np.allclose(z, want, equal_nan=True)
    assert hm["text"][0][1] == ("undefined" if d["spearman"][names[0]][names[1]] is None
                                else f"{d['spearman'][names[0]][names[1]]:.3f}")
    bars = data["figures"]["diag-bounds"]["data"]
    assert [b["name"] for b in bars] == ["at the lower bound", "at the upper bound"]
    for b, side in zip(bars, ("lower", "upper")):
        assert b["y"] == pytest.approx([100 * d["at_bounds"][v][side] for v in run["variables"]])
    text = (small_run / "report.html").read_text(encoding="utf-8")
    assert d["summary"] in text.replace("&#x27;", "'")
    for w in d["warnings"]:
        assert w in text.replace("&#x27;", "'")


def test_in_a_browser_the_heatmap_is_drawn_with_its_values(small_run):
    run = json.loads((small_run / "run.json").read_text())
    d = run["front_diagnostics"]
    names = run["objectives"]
    with browser_page() as (page, errors):
        page.goto((small_run / "report.html").as_uri())
        page.wait_for_function("document.getElementById('diag-spearman').dataset.drawn === 'yes'", timeout=120_000)
        assert page.evaluate("document.querySelectorAll('#diag-spearman .hm image, #diag-spearman .heatmaplayer *')"
                             ".length") > 0
        shown = page.evaluate("Array.from(document.querySelectorAll('#diag-spearman .heatmaplayer text')).map(t => "
                              "t.textContent)")
        want = ["undefined" if d["spearman"][a][b] is None else f"{d['spearman'][a][b]:.3f}" for a in names for b in names]
        assert sorted(shown) == sorted(want)
        assert page.evaluate("document.querySelectorAll('#diag-bounds .bars .point').length") == 2 * len(run["variables"])
        items = page.evaluate("Array.from(document.querySelectorAll('#diag-warnings li')).map(li => li.textContent)")
        assert items == d["warnings"]
        assert errors == []


def test_an_older_run_json_through_the_python_api_says_the_diagnostics_are_missing(small_run, tmp_path):
    import shutil

    from hdopt.io.report import write_report

    folder = tmp_path / "old"
    shutil.copytree(small_run, folder)
    run = json.loads((folder / "run.json").read_text())
    del run["front_diagnostics"]
    (folder / "run.json").write_text(json.dumps(run))
    data = embedded(write_report(folder))                       # no diagnose: nothing to compute them with
    assert data["diagnostics"] is None and "diag-spearman" not in data["figures"]
    assert "not in run.json" in data["diagnostics_source"]
    assert "Front diagnostics: not in run.json" in (folder / "report.html").read_text(encoding="utf-8")
    code, out = cli("report", folder)                           # the command computes them
    assert code == 0, out
    data = embedded(folder / "report.html")
    assert data["diagnostics"]["warnings"] == json.loads((small_run / "run.json").read_text())["front_diagnostics"][
        "warnings"]
