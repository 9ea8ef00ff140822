"""The files of OUTPUTS.md for an analysis, written atomically (temporary file, then rename)."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .. import __version__
from ..engine.analysis import CS_PROFILES, Analysis
from ..metrics import UM_PER_MM
from ..model.profile import SEGMENTS

_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write(path: str | os.PathLike, write: Callable[[str], None]) -> None:
    """Call write(tmp_path) and move the result onto path in one rename: never a partial file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)        # mkstemp makes 0600; results are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def clean_json(obj):
    """JSON-ready copy: numpy scalars to Python, NaN and infinities to null."""
    if isinstance(obj, dict):
        return {str(k): clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [clean_json(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def write_json(path, data: dict) -> None:
    text = json.dumps(clean_json(data), indent=1, allow_nan=False) + "\n"
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def write_csv(path, frame: pd.DataFrame) -> None:
    atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.12g"))


def first_order_shares(tolerance: dict, name: str) -> list[tuple]:
    """Each toleranced key's first-order share of metric name's spread, from a tolerance.json: (|dm/dp| sigma,
    dm/dp, sigma, the key as the model names it, its config key), smallest first (a tornado's bottom bar);
    a key without a finite sensitivity is left out."""
    sens = (tolerance.get("sensitivities") or {}).get(name) or {}
    rows = []
    for label, m in tolerance["model"].items():
        s = sens.get(m["key"])
        if isinstance(s, (int, float)) and math.isfinite(s):
            rows.append((abs(s) * float(m["sigma"]), s, float(m["sigma"]), label, m["key"]))
    return sorted(rows, key=lambda r: r[0])


def summary(a: Analysis, config: dict | None = None) -> dict:
    t = a.tooth
    z = a.zones
    return {
        "hdopt_version": __version__,
        "design": {"rho_a": a.design.rho_a, "rho_f": a.design.rho_f, "gamma_deg": math.degrees(t.gamma)},
        "derived": a.derived(),
        "flank": {"length_mm": t.l3, "l1": t.l1, "l2": t.l2, "l3": t.l3,
                  "A": list(t.A), "B": list(t.B), "C": list(t.C), "D": list(t.D)},
        "metrics": {**a.metrics(),
                    "blank_zone_between_deg": [math.degrees(v) for v in z.blank_between] if z.blank_between else None,
                    "double_contact_distance_um": ([float(a.secondary_distance.min() * UM_PER_MM),
                                                    float(a.secondary_distance.max() * UM_PER_MM)]
                                                   if a.secondary_distance.size else None)},
        "fitted_cs": a.fitted_summary(),
        "fitted_cs_error": None if a.fitted_error is None else {"rule": a.fitted_error.rule,
                                                                "detail": a.fitted_error.detail},
        **({"given_cs": a.given_summary(),
            "given_cs_error": None if a.given_error is None else {"rule": a.given_error.rule,
                                                                  "detail": a.given_error.detail}}
           if "given" in a.profiles() else {}),
        "flank_offsets_um": {"flexspline": a.design.fs_offset * UM_PER_MM, "circular": a.design.cs_offset * UM_PER_MM},
        "config": config,
    }


def frames(a: Analysis) -> dict[str, pd.DataFrame]:
    """The CSV tables of OUTPUTS.md."""
    seg_names = np.array(SEGMENTS)
    t = a.tooth
    u = np.linspace(0.0, t.l3, a.numerics.n_flank)
    x, y, nx, ny = t.point_normal(u)
    fs = pd.DataFrame({"u": u, "x1": x, "y1": y, "nx": nx, "ny": ny, "segment": seg_names[t.segment_index(u)]})
    c = a.contacts
    conj = pd.DataFrame({"u": c.u, "segment": seg_names[c.segment], "branch": c.branch,
                         "phi_deg": np.degrees(c.phi), "phi1_deg": np.degrees(a.wave.polar(c.phi1)), "x2": c.x2, "y2": c.y2})
    cs = a.conjugate_cs
    csc = pd.DataFrame({"x2": cs.x2, "y2": cs.y2, "u": cs.u, "phi_deg": np.degrees(cs.phi),
                        "segment": seg_names[cs.segment]})
    rows = []
    n_pairs = a.design.z_f // 4 + 1
    for name in a.profiles():
        b = a.backlash.get(name)
        for j in range(n_pairs):
            phi_deg = j * 360.0 / a.design.z_f
            if b is None:
                rows.append((name, j, phi_deg, np.nan, np.nan, np.nan, False))
                continue
            p = b.pairs
            rows.append((name, j, phi_deg, p.gap_left[j] * UM_PER_MM, p.gap_right[j] * UM_PER_MM,
                         p.backlash[j] * UM_PER_MM, bool(p.engaged[j])))
    bl = pd.DataFrame(rows, columns=["cs_profile", "j", "phi_deg", "gap_left_um", "gap_right_um",
                                     "backlash_um", "engaged"])
    curves = [pd.DataFrame({"cs_profile": name, "phi_deg": np.degrees(b.curve_phi), "gap_right_um": b.curve_gap * UM_PER_MM})
              for name in CS_PROFILES if (b := a.backlash.get(name)) is not None]
    gc = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(columns=["cs_profile", "phi_deg", "gap_right_um"])
    return {"fs_profile.csv": fs, "conjugate.csv": conj, "cs_conjugate.csv": csc, "backlash.csv": bl,
            "gap_curve.csv": gc}


def write_analysis(a: Analysis, out: str | os.PathLike, config: dict | None = None,
                   face: dict | None = None) -> list[Path]:
    """The files of OUTPUTS.md for the analysis a in out; face: summary.json's `face` block (MODEL.md §12)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, frame in frames(a).items():
        write_csv(out / name, frame)
        written.append(out / name)
    write_json(out / "summary.json", summary(a, config) if face is None else {**summary(a, config), "face": face})
    written.append(out / "summary.json")
    return written
