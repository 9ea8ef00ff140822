"""Designs and objectives several test files check (the fixtures on them: `conftest.py`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import hdopt
from hdopt.problem.objectives import Objectives

REPO = Path(__file__).resolve().parents[2]
TAU = 0.5     # um: the smooth variant's temperature the checks use
SMOOTH_DESIGNS = np.array([[0.62, 0.62, 11.8],      # runs into the CS by 3 um: an end of engagement
                           [0.5, 0.8, 14.0],        # 14.8 um of clearance at a dip beyond the exit wall
                           [0.7, 0.55, 9.5]])


def random_designs(n, seed=5):
    """n designs (rho_a, rho_f, gamma_deg) uniform over the optimisation's default bounds."""
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(0.45, 0.85, n), rng.uniform(0.45, 0.85, n), rng.uniform(7.0, 16.0, n)]


def seed_objectives() -> Objectives:
    return hdopt.Objectives(hdopt.load_config(REPO / "configs" / "seed_base.yaml"))   # the public path


def smooth_objectives(tau: float) -> Objectives:
    cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml",
                            ["optimise.objectives=[backlash_max_um, interference_margin_um, backlash_mean_um]",
                             f"optimise.smoothing_um={tau}"])
    return hdopt.Objectives(cfg)
