"""Shared fixtures: reference designs as small functions returning fresh objects, analyses cached."""
from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import pytest

# the tests' helpers (brute force, gradient check, gap model) import by their names
sys.path.insert(0, str(Path(__file__).resolve().parent / "support"))

from hdopt.engine.analysis import analyse
from hdopt.model.design import Design, Numerics, seed_base

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HDOPT_SHARED", REPO.parent / "shared"))
REFERENCE = SHARED / "reference" / "seed_base.json"


def other_gear_set() -> Design:
    """m 0.5, Zf 100, Zc 102 (the gear set of Liu et al. 2025) with a double-arc tooth of our own."""
    return Design(m=0.5, z_f=100, z_c=102, w0=0.5, ha=0.55, hf=0.75, ks=0.5, tb=0.12, tc=0.18, rim=1.8,
                  ha_c=0.55, hf_c=0.75, rho_a=0.95, rho_f=1.05, gamma=math.radians(9.0))


def four_tooth_difference() -> Design:
    """m 0.25, Zf 200, Zc 204: a larger tooth difference and deformation."""
    return Design(m=0.25, z_f=200, z_c=204, w0=0.5, ha=0.6, hf=0.8, ks=0.5, tb=0.15, tc=0.15, rim=1.6,
                  ha_c=0.6, hf_c=0.8, rho_a=0.45, rho_f=0.5, gamma=math.radians(14.0))


def seed_variant() -> Design:
    return replace(seed_base(), rho_a=0.5, rho_f=0.75, gamma=math.radians(9.0))


def narrow_primary() -> Design:
    """m 0.5, Zf 200, Zc 202: the convex arc's primary contacts all lie within 0.05 deg of pose, less than
    a grid step (a whole piece the first solver missed; the brute force found it)."""
    return replace(seed_base(), m=0.5, z_f=200, z_c=202, w0=0.5, rho_a=0.552, rho_f=1.014, gamma=math.radians(8.49))


DESIGNS = {"seed_base": seed_base, "seed_variant": seed_variant, "other_gear_set": other_gear_set,
           "four_tooth_difference": four_tooth_difference, "narrow_primary": narrow_primary}


@lru_cache(maxsize=None)
def cached_analysis(name: str, n_flank: int | None = None):
    """The analysis of a named design with the default numerics (n_flank: that many flank points instead,
    for checks that difference along the conjugate curve)."""
    return analyse(DESIGNS[name](), Numerics() if n_flank is None else Numerics(n_flank=n_flank))


@pytest.fixture(scope="session")
def seed_analysis():
    return cached_analysis("seed_base")


@pytest.fixture(scope="session")
def reference():
    if not REFERENCE.exists():
        pytest.skip(f"the reference results are not at {REFERENCE} (set HDOPT_SHARED to the shared folder)")
    return json.loads(REFERENCE.read_text())


# -- the objectives several files check (`support/cases.py`) ------------------------------------------------
@pytest.fixture(scope="module")
def obj():
    from cases import seed_objectives

    return seed_objectives()


@pytest.fixture(scope="module")
def smooth():
    from cases import TAU, smooth_objectives

    return smooth_objectives(TAU)


@pytest.fixture(scope="module")
def exact():
    from cases import smooth_objectives

    return smooth_objectives(0.0)
