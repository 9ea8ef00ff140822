"""The files of a face (OUTPUTS.md, MODEL.md §12): sections.csv and sections_backlash.csv.

They read a face's result (`workflows.face.FaceResult`: z, w0, metrics, analyses, and its CS profile
`given`) as given; io does not import the workflow.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics import UM_PER_MM
from .results import write_csv

SECTIONS_CSV, SECTIONS_BACKLASH_CSV = "sections.csv", "sections_backlash.csv"
FACE_PROFILE = "given"              # the engine's profile of the fixed CS (the face's `source` says which)


def sections_frame(res) -> pd.DataFrame:
    """sections.csv: k, z_mm, w0_mm, cs_profile (the fixed CS: fitted of the design section, or given) and
    every §7 scalar metric of each section."""
    n = len(res.z)
    return pd.DataFrame({"k": np.arange(n), "z_mm": res.z, "w0_mm": res.w0, "cs_profile": [res.source] * n,
                         **{m: v for m, v in res.metrics.items()}})


def sections_backlash_frame(res) -> pd.DataFrame:
    """sections_backlash.csv: k, z_mm, j, phi_deg, gap_left_um, gap_right_um, backlash_um, engaged: each
    tooth pair of each section against the fixed CS."""
    rows = []
    for k, a in enumerate(res.analyses):
        p = a.backlash[FACE_PROFILE].pairs
        for j in range(len(p.backlash)):
            rows.append((k, float(res.z[k]), j, j * 360.0 / a.design.z_f, p.gap_left[j] * UM_PER_MM,
                         p.gap_right[j] * UM_PER_MM, p.backlash[j] * UM_PER_MM, bool(p.engaged[j])))
    return pd.DataFrame(rows, columns=["k", "z_mm", "j", "phi_deg", "gap_left_um", "gap_right_um", "backlash_um",
                                       "engaged"])


def write_face(res, out: str | os.PathLike) -> list[Path]:
    """sections.csv and sections_backlash.csv of the face's result in out."""
    out = Path(out)
    write_csv(out / SECTIONS_CSV, sections_frame(res))
    write_csv(out / SECTIONS_BACKLASH_CSV, sections_backlash_frame(res))
    return [out / SECTIONS_CSV, out / SECTIONS_BACKLASH_CSV]
