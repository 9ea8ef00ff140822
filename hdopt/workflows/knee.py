"""The knee design of an optimise folder as `--set` arguments of its config's keys (`make demo`):

    python -m hdopt.workflows.knee results/seed_pareto     # --set flexspline.rho_a=0.45 ...
"""
from __future__ import annotations

import json
import sys
from pathlib import Path


def knee_arguments(folder: str | Path) -> list[str]:
    """`--set KEY=VALUE` of each variable of the folder's knee design (selected.json)."""
    from ..config import SHORT_VARIABLES

    knee = json.loads((Path(folder) / "selected.json").read_text(encoding="utf-8")).get("knee")
    if knee is None:
        raise SystemExit(f"{folder}/selected.json has no knee design")
    return [f"--set={SHORT_VARIABLES.get(name, name)}={value!r}" for name, value in knee["design"].items()]


if __name__ == "__main__":
    print(" ".join(knee_arguments(sys.argv[1])))
