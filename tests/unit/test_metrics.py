"""The metric registry (hdopt.metrics): every path reports what it lists, in its units."""
from dataclasses import replace

import numpy as np
import pytest
from conftest import cached_analysis

from hdopt.engine.analysis import analyse
from hdopt.engine.batch import Batch
from hdopt.engine.grid import Shared
from hdopt.metrics import (
    DIFFERENTIABLE,
    METRICS,
    PROFILES,
    SENSES,
    flat_metrics,
    flat_names,
    resolve,
)


def test_flat_metrics_are_the_registry():
    assert set(flat_metrics(cached_analysis("seed_base"))) == set(flat_names())


def test_the_engine_reports_every_registered_metric():
    f = cached_analysis("seed_base").fitted_cs        # given: its own fitted CS, offset by 1 um
    given = f.circles
    a = analyse(replace(cached_analysis("seed_base").design, given_cs=given, cs_offset=1e-3))
    res = Batch(Shared(a.numerics, a.design.z_f), [a.tooth], [a.design], profiles=PROFILES, full=True).run()
    flat = flat_metrics(a)
    for m in METRICS:
        for prof in (PROFILES if m.per_profile else (None,)):
            got = res.metrics[(m.name, prof)][0]
            assert np.isfinite(got) or m.name == "fitted_cs_max_dev_um", (m.name, prof)
            assert got == pytest.approx(flat[f"{prof}_{m.name}" if prof else m.name], rel=1e-15), (m.name, prof)


def test_names_units_and_senses_agree():
    for m in METRICS:
        suffix = m.name.rsplit("_", 1)[-1]
        assert m.unit == ({"um": "um", "mm": "mm", "deg": "deg"}.get(suffix, "") if suffix != "radius" else "mm"), m
        assert (m.unit == "um") == (m.scale == 1e3) and (m.unit == "deg") == (m.scale != 1e3 and m.scale != 1.0)
    assert DIFFERENTIABLE <= set(SENSES)
    for name, sense in SENSES.items():
        base, prof, s = resolve(name, "fitted")
        assert s == sense and (prof is not None) == next(m.per_profile for m in METRICS if m.name == base)
    with pytest.raises(KeyError):
        resolve("no_such_metric_um", "fitted")
