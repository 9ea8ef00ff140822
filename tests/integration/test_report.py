"""`hdopt report` (OUTPUTS.md): one self-contained page for an optimise, analyse, study and tolerance folder;
its numbers are the folder's; in a real browser (headless Chromium): no console errors, every plot drawn,
a front point's tooltip, a click showing that design's backlash, a screenshot that is not blank."""
from __future__ import annotations

import io
import json
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from browser import browser_page, embedded, values
from conftest import REPO
from typer.testing import CliRunner

import hdopt
from hdopt.cli import app
from hdopt.engine.analysis import analyse
from hdopt.io.report import folder_kind

FAST = ["analysis.pose_samples=361", "analysis.flank_samples=121", "analysis.gap_flank_samples=81",
        "analysis.gap_pose_samples=91"]
SMALL = ["optimise.pop_size=16", "optimise.generations=4", *FAST]
TOL_SAMPLES = 150


def cli(*args):
    """The command in-process (typer's runner): (exit code, output)."""
    r = CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.output


def sets(overrides):
    return [a for o in overrides for a in ("--set", o)]





def traces(fig: dict, name: str) -> list[dict]:
    return [t for t in fig["data"] if t.get("name") == name]


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """An optimise, an analyse, a study and a tolerance folder, each with the report its command writes."""
    root = tmp_path_factory.mktemp("report")
    code, out = cli("optimise", REPO / "configs" / "seed_pareto.yaml", "--out", root / "opt", *sets(SMALL))
    assert code == 0, out
    code, out = cli("analyse", REPO / "configs" / "seed_base.yaml", "--out", root / "an", *sets(FAST))
    assert code == 0, out
    code, out = cli("study", REPO / "configs" / "seed_base.yaml", "--out", root / "st",
                    "--set", "study.sweeps={rho_a: [0.5, 0.6, 0.7], gamma_deg: [10, 12]}", *sets(FAST))
    assert code == 0, out
    code, out = cli("tolerance", REPO / "configs" / "seed_tolerance.yaml", "--out", root / "tol",
                    "--set", f"tolerance.samples={TOL_SAMPLES}", *sets(FAST))
    assert code == 0 and "report.html" in out, out        # tolerance writes its report itself
    code, out = cli("report", root / "an")                 # analyse writes none: the command does
    assert code == 0 and "report.html" in out, out
    return {"optimise": root / "opt", "analyse": root / "an", "study": root / "st", "tolerance": root / "tol"}


@pytest.fixture(scope="module")
def face_folder(tmp_path_factory):
    """An analyse folder with a face (configs/seed_face.yaml) and its report."""
    out = tmp_path_factory.mktemp("report_face") / "face"
    code, text = cli("analyse", REPO / "configs" / "seed_face.yaml", "--out", out, *sets(FAST))
    assert code == 0, text
    code, text = cli("report", out)
    assert code == 0 and "report.html" in text, text
    return out


def test_every_kind_gets_one_self_contained_page(folders):
    for kind, folder in folders.items():
        page = folder / "report.html"
        text = page.read_text(encoding="utf-8")
        assert embedded(page)["kind"] == kind
        # plotly.js inside the file; nothing fetched from a network
        assert "Plotly" in text and len(text) > 3_000_000
        assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text)


def test_the_front_and_its_marks_are_the_folder_files(folders):
    folder = folders["optimise"]
    data = embedded(folder / "report.html")
    front = pd.read_csv(folder / "pareto.csv")
    run = json.loads((folder / "run.json").read_text())
    assert data["front"]["eval_id"] == front["eval_id"].tolist()
    for c in (*run["variables"], *run["objectives"]):
        assert data["front"][c] == front[c].tolist(), c                      # the numbers of pareto.csv, exactly
    selected = json.loads((folder / "selected.json").read_text())
    roles = {r["role"]: r["eval_id"] for r in data["table"]["rows"]}
    assert roles["knee"] == selected["knee"]["eval_id"] and data["first"] == selected["knee"]["eval_id"]
    assert set(data["curves"]) == {str(i) for i in front["eval_id"]}


def test_the_front_designs_curves_are_those_of_analyse(folders):
    """The report analyses the front again with the batched engine: each design's backlash per pair and gap
    over the path equal its own `analyse` (the run's config)."""
    folder = folders["optimise"]
    data = embedded(folder / "report.html")
    run = json.loads((folder / "run.json").read_text())
    cfg = hdopt.load_config(run["config"])
    front = pd.read_csv(folder / "pareto.csv")
    for _, row in front.head(3).iterrows():
        d = hdopt.Objectives(cfg).design([row[v] for v in run["variables"]])
        b = analyse(d, cfg.numerics()).backlash["fitted"]
        c = data["curves"][str(int(row["eval_id"]))]
        got = np.array([np.nan if v is None else v for v in c["backlash"]], dtype=float)
        assert np.allclose(got, b.pairs.backlash * 1e3, atol=1e-4, equal_nan=True)
        gap = np.array([np.nan if v is None else v for v in c["gap"]], dtype=float)
        assert np.allclose(gap, b.curve_gap * 1e3, atol=1e-4, equal_nan=True)
        assert np.allclose(c.get("gap_phi", data["gap_phi"]), np.degrees(b.curve_phi), atol=1e-4)


def test_analyse_and_study_pages_hold_the_folder_files(folders):
    data = embedded(folders["analyse"] / "report.html")
    bl = pd.read_csv(folders["analyse"] / "backlash.csv")
    got = np.array([np.nan if v is None else v for v in data["backlash"]["backlash_um"]], dtype=float)
    assert np.array_equal(got, bl["backlash_um"].to_numpy(), equal_nan=True)
    summary = json.loads((folders["analyse"] / "summary.json").read_text())
    assert data["summary"]["fitted"]["interference_margin_um"] == summary["metrics"]["fitted"]["interference_margin_um"]
    data = embedded(folders["study"] / "report.html")
    df = pd.read_csv(folders["study"] / "study.csv")
    assert data["study"]["rho_a"] == df["rho_a"].tolist()
    assert set(data["figures"]) == {"sweep-rho_a", "sweep-gamma_deg"}
    assert "<table class='trend'>" in data["trends_html"]


def test_the_face_page_holds_the_sections_and_a_planar_page_none(folders, face_folder):
    """With a face (MODEL.md §12): the margin, least gap and working backlash along the face are sections.csv's,
    the heatmap sections_backlash.csv's, the worst section named; without one, no face figure or fact."""
    data = embedded(face_folder / "report.html")
    sec = pd.read_csv(face_folder / "sections.csv")
    summary = json.loads((face_folder / "summary.json").read_text())
    along = data["figures"]["face-metrics"]
    for name, label in (("interference_margin_um", "interference margin"), ("least_gap_um", "least gap"),
                        ("backlash_working_mean_um", "working backlash mean")):
        (t,) = traces(along, label)
        assert np.allclose(values(t["x"]), sec["z_mm"]) and np.allclose(values(t["y"]), sec[name], rtol=1e-12)
    worst = summary["face"]["interference_margin_um@face"]
    (w,) = traces(along, "worst section (margin)")
    assert values(w["x"])[0] == worst["z_mm"] and values(w["y"])[0] == pytest.approx(worst["value"])
    facts = dict(data["facts"])
    assert f"at z = {worst['z_mm']:g} mm" in facts["face: worst section of the margin"]
    heat = data["figures"]["face-backlash"]["data"][0]
    pairs = pd.read_csv(face_folder / "sections_backlash.csv")
    z = np.array(values(heat["z"]), dtype=float).reshape(len(sec), -1)
    b = pairs[pairs["k"] == 0].sort_values("j")
    want = np.where(b["engaged"], b["backlash_um"], np.nan)
    assert np.allclose(z[0], want, equal_nan=True, rtol=1e-12)
    plain = embedded(folders["analyse"] / "report.html")
    assert not {"face-metrics", "face-backlash"} & set(plain["figures"]) and "face" not in plain
    assert not any(str(k).startswith("face") for k, _ in plain["facts"])


def test_the_tolerance_page_holds_the_folder_files(folders):
    """The header, the band, the histograms, the scatter, the tornado and the table: tolerance.json,
    backlash_band.csv and samples.parquet, exactly."""
    folder = folders["tolerance"]
    data = embedded(folder / "report.html")
    summary = json.loads((folder / "tolerance.json").read_text())
    samples = pd.read_parquet(folder / "samples.parquet")
    ok = samples[samples["valid"].astype(bool)]
    band = pd.read_csv(folder / "backlash_band.csv")
    assert data["kind"] == "tolerance" and len(samples) == TOL_SAMPLES
    # the header: MODEL.md §11's two probabilities, each with its threshold and count, as the samples give them
    t = data["tolerance"]
    interfering = int((ok["interference_margin_um"] < 0.0).sum())
    overlapping = int((ok["least_gap_um"] < summary["overlap_threshold_um"]).sum())
    for key, want in (("interference_probability", interfering / len(ok)), ("interference_threshold_um", 0.0),
                      ("interfering_samples", interfering), ("overlap_probability", overlapping / len(ok)),
                      ("overlap_threshold_um", summary["overlap_threshold_um"]), ("overlapping_samples", overlapping)):
        assert t[key] == summary[key] == want, key
    assert (t["samples"], t["valid_samples"], t["seed"], t["cs_source"]) == (
        summary["samples"], summary["valid_samples"], summary["seed"], summary["cs"]["source"])
    facts = dict(data["facts"])
    assert facts["samples"] == TOL_SAMPLES and facts["seed"] == summary["seed"] and facts["fixed CS"] == "nominal"
    assert facts["interference probability"] == (f"{interfering / len(ok):.1%} (margin < 0 µm: {interfering} of "
                                                 f"{len(ok)} valid samples)")
    assert facts["overlap probability"] == (f"{overlapping / len(ok):.1%} (least gap < "
                                            f"{summary['overlap_threshold_um']:.4g} µm: {overlapping} of {len(ok)} valid "
                                            "samples)")
    assert data["headline"].startswith(f"Interference probability {interfering / len(ok):.1%}: the share of the "
                                       f"{len(ok)} valid samples whose interference margin is below 0 µm")
    assert (f"Overlap probability {overlapping / len(ok):.1%}: the share whose least gap is below "
            f"{summary['overlap_threshold_um']:.4g} µm") in data["headline"]
    # the band: backlash_band.csv, every column
    assert set(data["band"]) == set(band.columns)
    for c in band.columns:
        assert np.array_equal(values(data["band"][c]), band[c].to_numpy(dtype=float), equal_nan=True), c
    fig = data["figures"]["tol-band"]
    m = band["p5_um"].notna().to_numpy()
    assert np.array_equal(values(traces(fig, "p5 … p95 of the samples")[0]["y"]), band["p5_um"].to_numpy()[m])
    assert np.array_equal(values(traces(fig, "p95")[0]["y"]), band["p95_um"].to_numpy()[m])
    assert np.array_equal(values(traces(fig, "nominal")[0]["y"]), band["nominal_um"].dropna().to_numpy())
    # the histograms: each summary metric's valid samples, its nominal, the first order normal
    fig = data["figures"]["tol-histograms"]
    hist = traces(fig, "Monte Carlo")
    names = ["backlash_working_mean_um", "backlash_cv", "backlash_mean_um", "backlash_max_um", "least_gap_um",
             "interference_margin_um"]
    assert len(hist) == len(names)
    normal = traces(fig, "first order: normal (nominal, σ first order)")
    for h, nominal, curve, name in zip(hist, traces(fig, "nominal"), normal, names):
        assert np.array_equal(values(h["x"]), ok[name].to_numpy(dtype=float)), name
        assert values(nominal["x"]).tolist() == [summary["nominal"][name]] * 2
        x, y = values(curve["x"]), values(curve["y"])
        sd = summary["metrics"][name]["sd_linear"]
        assert x[np.argmax(y)] == pytest.approx(summary["nominal"][name])
        assert y.max() == pytest.approx(1 / (sd * np.sqrt(2 * np.pi)))
    # ... the margin's panel marks the interference threshold (0), the least gap's the overlap threshold
    axis = {name: h["xaxis"] for h, name in zip(hist, names)}
    othr = summary["overlap_threshold_um"]
    marks = [tr for tr in fig["data"] if "threshold" in tr.get("name", "")]
    assert {(tr["name"], tr["xaxis"], *values(tr["x"])) for tr in marks} == {
        (f"interference threshold (margin < 0 µm): P = {interfering / len(ok):.1%}", axis["interference_margin_um"], 0.0, 0.0),
        (f"overlap threshold (least gap < {othr:.3g} µm): P = {overlapping / len(ok):.1%}", axis["least_gap_um"], othr, othr)}
    # the scatter: each key's samples against the margin; the interfering ones those with a margin below 0
    fig = data["figures"]["tol-scatter"]
    keys = [m["key"] for m in summary["model"].values()]
    clear, hits = traces(fig, "no interference (margin ≥ 0 µm)"), traces(fig, "interference (margin < 0 µm)")
    assert len(clear) == len(hits) == len(keys)
    below = ok["interference_margin_um"].to_numpy() < 0.0
    for key, c, h in zip(keys, clear, hits):
        assert np.array_equal(values(c["x"]), ok[key].to_numpy()[~below]), key
        assert np.array_equal(values(h["x"]), ok[key].to_numpy()[below]), key
        assert np.array_equal(values(h["y"]), ok["interference_margin_um"].to_numpy()[below])
        assert np.array_equal(values(c["y"]), ok["interference_margin_um"].to_numpy()[~below])
    assert len(values(hits[0]["x"])) == summary["interfering_samples"]
    line = traces(fig, "interference threshold (0 µm)")
    assert len(line) == len(keys) and all(values(tr["y"]).tolist() == [0.0, 0.0] for tr in line)
    assert "interference margin" in fig["layout"]["title"]["text"]
    # the tornado: |dm/dp| sigma of each key, sorted, the sign as the colour
    fig = data["figures"]["tol-tornado"]
    for i, name in enumerate(["backlash_mean_um", "least_gap_um", "interference_margin_um"]):
        axis = "y" if i == 0 else f"y{i + 1}"
        bars = [(t["y"][k], t["x"][k], t["customdata"][k][1], t["marker"]["color"])
                for t in fig["data"] if t["yaxis"] == axis for k in range(len(t["y"]))]
        sens = summary["sensitivities"][name]
        want = {m["key"]: abs(sens[m["key"]]) * m["sigma"] for m in summary["model"].values()}
        assert len(bars) == len(want)
        for _, x, s, colour in bars:
            assert colour == ("#27ae60" if s >= 0 else "#c0392b")
        assert sorted(x for _, x, _, _ in bars) == pytest.approx(sorted(want.values()))
        order = fig["layout"][axis.replace("y", "yaxis")]["categoryarray"]
        share = {label: x for label, x, _, _ in bars}
        assert [share[c] for c in order] == sorted(share.values())          # the largest on top
    # the table: every metric of tolerance.json, nominal, Monte Carlo and first order
    rows = {r["metric"]: r for r in data["table"]["rows"]}
    assert set(rows) == set(summary["metrics"])
    assert [r["metric"] for r in data["table"]["rows"]][:len(names)] == names
    for name, st in summary["metrics"].items():
        assert rows[name]["nominal"] == summary["nominal"][name]
        for c in ("mean", "sd", "sd_linear", "p1", "p5", "p50", "p95", "p99"):
            assert rows[name][c] == st.get(c), (name, c)
    text = (folder / "report.html").read_text(encoding="utf-8")
    assert "<table class='trend' id='tolerance-stats'>" in text and "σ first order" in text


def test_the_folder_kind_follows_from_its_files(folders, tmp_path):
    import shutil

    for kind, folder in folders.items():
        assert folder_kind(folder) == kind
    # tolerance.json alone is not a tolerance folder; with samples.parquet it is (the band drawn where it is)
    part = tmp_path / "part"
    part.mkdir()
    shutil.copy(folders["tolerance"] / "tolerance.json", part)
    assert folder_kind(part) is None
    code, out = cli("report", part)
    assert code == 2 and "tolerance" in out and "samples.parquet" in out, out
    shutil.copy(folders["tolerance"] / "samples.parquet", part)
    assert folder_kind(part) == "tolerance"
    code, out = cli("report", part)
    assert code == 0, out
    data = embedded(part / "report.html")
    assert data["band"] is None and "tol-band" not in data["figures"]
    assert {"tol-histograms", "tol-tornado", "tol-scatter"} <= set(data["figures"])


def test_a_tolerance_json_of_one_probability_shows_it_as_the_overlap(folders, tmp_path):
    """A tolerance.json written before MODEL.md §11 had two probabilities: its interference_probability was
    the least gap's share below minus the fit's deviation, the overlap one today; the page shows it as such,
    and the margin's as not in the file (the report counts no sample itself)."""
    import shutil

    folder = tmp_path / "one-probability"
    shutil.copytree(folders["tolerance"], folder)
    summary = json.loads((folder / "tolerance.json").read_text())
    p, thr = summary["overlap_probability"], summary["overlap_threshold_um"]
    for key in ("overlap_probability", "overlap_threshold_um", "overlapping_samples", "interfering_samples",
                "probability_samples"):
        del summary[key]
    summary["interference_probability"], summary["interference_threshold_um"] = p, thr
    (folder / "tolerance.json").write_text(json.dumps(summary))
    code, out = cli("report", folder)
    assert code == 0, out
    data = embedded(folder / "report.html")
    facts = dict(data["facts"])
    assert facts["overlap probability"] == f"{p:.1%} (least gap < {thr:.4g} µm)"
    assert facts["interference probability"].startswith("— (not in this tolerance.json")
    assert data["tolerance"]["overlap_probability"] == p and data["tolerance"]["interference_probability"] is None
    marks = [t["name"] for t in data["figures"]["tol-histograms"]["data"] if "threshold" in t.get("name", "")]
    assert marks == [f"overlap threshold (least gap < {thr:.3g} µm): P = {p:.1%}"]
    assert not traces(data["figures"]["tol-scatter"], "interference (margin < 0 µm)")


def test_no_report_skips_it_and_a_folder_of_nothing_is_exit_2(tmp_path):
    code, out = cli("study", REPO / "configs" / "seed_base.yaml", "--out", tmp_path / "st", "--no-report",
                    "--set", "study.sweeps={rho_a: [0.5, 0.6]}", *sets(FAST))
    assert code == 0 and not (tmp_path / "st" / "report.html").exists()
    (tmp_path / "empty").mkdir()
    for folder in (tmp_path / "empty", tmp_path / "missing"):
        code, out = cli("report", folder)
        assert code == 2 and "DIR" in out and "report.html" not in out
        if folder.exists():
            assert "tolerance" in out                                 # the message names every kind there is


def test_report_and_plot_never_unpickle_what_a_folder_holds(folders, tmp_path):
    """A folder received from someone else: a checkpoint that would run code when unpickled is not read."""
    import shutil

    folder = tmp_path / "received"
    shutil.copytree(folders["optimise"], folder)
    marker = tmp_path / "unpickled"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    (folder / "checkpoint.pkl").write_bytes(pickle.dumps(Payload()))
    (folder / "checkpoint.prev.pkl").write_bytes(pickle.dumps(Payload()))
    assert cli("report", folder)[0] == 0
    assert cli("plot", folder)[0] == 0
    tol = tmp_path / "received-tolerance"
    shutil.copytree(folders["tolerance"], tol)
    (tol / "checkpoint.pkl").write_bytes(pickle.dumps(Payload()))
    assert cli("report", tol)[0] == 0
    assert not marker.exists()


def test_the_report_command_as_a_subprocess(folders):
    r = subprocess.run([sys.executable, "-m", "hdopt.cli", "report", str(folders["study"])], capture_output=True,
                       text=True, timeout=300, env={**os.environ, "COLUMNS": "200"})
    assert r.returncode == 0 and "report.html" in r.stdout, r.stderr


# ------------------------------------------------------------------------------------- in a real browser
def _open(page, path: Path):
    page.goto(path.as_uri())
    page.wait_for_function("window.hdoptData !== undefined", timeout=120_000)
    for fid in page.evaluate("window.hdoptData.lazy || []"):       # drawn as they come near the view
        page.locator(f"#{fid}").scroll_into_view_if_needed()
        page.wait_for_function(f"document.getElementById('{fid}').dataset.drawn === 'yes'", timeout=120_000)
    page.evaluate("window.scrollTo(0, 0)")
    page.wait_for_timeout(300)


def _drawn(page, fid: str) -> int:
    """The plot's drawn nodes: its SVG layers' children, and its WebGL canvases."""
    return page.evaluate(f"""() => {{
        const el = document.getElementById('{fid}');
        const svg = Array.from(el.querySelectorAll('svg.main-svg')).reduce((n, s) => n + s.querySelectorAll('*').length, 0);
        return svg + el.querySelectorAll('canvas').length;
    }}""")


def _not_blank(png: bytes) -> float:
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")
    return float(img[..., :3].std())


@pytest.mark.parametrize("kind", ["optimise", "analyse", "study", "tolerance", "face"])
def test_in_a_browser_every_plot_is_drawn_without_errors(folders, kind, tmp_path, request):
    folder = request.getfixturevalue("face_folder") if kind == "face" else folders[kind]   # face: an analyse one
    with browser_page() as (page, errors):
        _open(page, folder / "report.html")
        ids = page.evaluate("Object.keys(window.hdoptData.figures)")
        assert ids
        for fid in ids:
            assert _drawn(page, fid) > 20, fid
        shot = page.screenshot(full_page=True)
        (tmp_path / f"{kind}.png").write_bytes(shot)
        assert _not_blank(shot) > 0.05
        assert errors == []


def test_in_a_browser_the_tolerance_page_shows_both_probabilities(folders):
    """The headline and the facts as drawn say both probabilities with their thresholds; the histograms'
    legend shows both threshold marks and the scatter's legend the samples split by their margin."""
    summary = json.loads((folders["tolerance"] / "tolerance.json").read_text())
    pi, po = f"{summary['interference_probability']:.1%}", f"{summary['overlap_probability']:.1%}"
    othr = summary["overlap_threshold_um"]
    with browser_page() as (page, errors):
        _open(page, folders["tolerance"] / "report.html")
        headline = page.inner_text("p.headline")
        assert f"Interference probability {pi}" in headline and "interference margin is below 0 µm" in headline
        assert f"Overlap probability {po}" in headline and f"least gap is below {othr:.4g} µm" in headline
        facts = dict(page.evaluate("Array.from(document.querySelectorAll('table.facts tr')).map("
                                   "r => [r.cells[0].innerText, r.cells[1].innerText])"))
        assert facts["interference probability"].startswith(f"{pi} (margin < 0 µm: {summary['interfering_samples']} of")
        assert facts["overlap probability"].startswith(f"{po} (least gap < {othr:.4g} µm: "
                                                       f"{summary['overlapping_samples']} of")

        def legend(fid):
            return page.evaluate(f"Array.from(document.querySelectorAll('#{fid} .legendtext')).map(t => t.textContent)")

        shown = legend("tol-histograms")
        assert f"interference threshold (margin < 0 µm): P = {pi}" in shown
        assert f"overlap threshold (least gap < {othr:.3g} µm): P = {po}" in shown
        shown = legend("tol-scatter")
        assert {"interference (margin < 0 µm)", "no interference (margin ≥ 0 µm)", "interference threshold (0 µm)"} <= set(shown)
        assert errors == []


def test_in_a_browser_a_front_point_tells_its_design_and_a_click_shows_its_backlash(folders):
    folder = folders["optimise"]
    data = embedded(folder / "report.html")
    with browser_page() as (page, errors):
        _open(page, folder / "report.html")
        knee = data["first"]
        assert page.text_content("#detail-id").startswith(f"eval_id {knee}")          # the knee, to start with
        # a front point of the scatter matrix (objective 0 against 1), where the page draws it
        at = page.evaluate("""() => {
            const gd = document.getElementById('front-matrix'), L = gd._fullLayout, t = gd._fullData[0];
            const i = Math.floor(t.dimensions[0].values.length / 2), r = gd.getBoundingClientRect();
            return {x: r.left + L.xaxis._offset + L.xaxis.l2p(t.dimensions[0].values[i]),
                    y: r.top + L.yaxis2._offset + L.yaxis2.l2p(t.dimensions[1].values[i])};
        }""")
        page.mouse.move(at["x"], at["y"])
        page.wait_for_selector("#front-matrix .hoverlayer .hovertext", timeout=10_000)
        tip = page.text_content("#front-matrix .hoverlayer .hovertext")
        m = re.search(r"eval_id (\d+)", tip)
        assert m and "backlash working mean [µm]" in tip and "teeth in contact" in tip and "ρa [mm]" in tip, tip
        eid = int(m.group(1))
        assert eid in data["front"]["eval_id"]
        page.mouse.click(at["x"], at["y"])
        page.wait_for_function(f"document.getElementById('detail-id').textContent.startsWith('eval_id {eid}')",
                               timeout=10_000)
        shown = page.evaluate("document.getElementById('detail-backlash').data[0].y")
        want = data["curves"][str(eid)]["backlash"]
        assert shown == want and sum(v is not None for v in shown) > 5
        assert page.evaluate("document.querySelectorAll('#detail-backlash .bars .point').length") > 5
        assert page.evaluate("document.getElementById('detail-gap').data[0].y.length") > 20
        # the table: sortable, and a row shows its design
        page.click("#selected thead th:nth-child(2)")
        page.click("#selected tbody tr:last-child")
        last = int(page.text_content("#selected tbody tr:last-child td:nth-child(2)"))
        assert page.text_content("#detail-id").startswith(f"eval_id {last}")
        assert errors == []


def test_points_the_refinement_added_have_negative_ids(folders, tmp_path):
    """A refined point has no eval_id in pareto.csv: the page numbers them -1, -2, ... and analyses them too."""
    import shutil

    folder = tmp_path / "refined"
    shutil.copytree(folders["optimise"], folder)
    front = pd.read_csv(folder / "pareto.csv")
    extra = front.tail(1).assign(eval_id=np.nan, source="refine")
    pd.concat([front, extra], ignore_index=True).to_csv(folder / "pareto.csv", index=False)
    assert cli("report", folder)[0] == 0
    data = embedded(folder / "report.html")
    assert data["front"]["eval_id"][-1] == -1 and data["refined"] == 1 and "-1" in data["curves"]
