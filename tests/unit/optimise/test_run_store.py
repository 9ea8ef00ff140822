"""hdopt.run_store.Writer: a run's generation files, written in the background in order."""
from __future__ import annotations

import pickle

import pyarrow as pa
import pytest

from hdopt.optimise import run_store


def table(gen: int) -> pa.Table:
    return pa.table({"eval_id": [gen], "generation": [gen]})


def test_generations_are_written_in_order_chunk_then_checkpoint(tmp_path):
    with run_store.Writer(tmp_path) as w:
        for gen in (1, 2, 3):
            w.generation(gen, table(gen), {"generation": gen})
    assert [g for g, _ in run_store.chunks(tmp_path)] == [1, 2, 3]
    assert run_store.load_checkpoint(tmp_path) == {"generation": 3}
    assert not [p for p in tmp_path.rglob("*.tmp")]


def test_a_failed_chunk_stops_every_later_write_and_is_raised(tmp_path, monkeypatch):
    real = run_store.write_chunk

    def chunk(out, gen, t):
        if gen == 2:
            raise OSError(28, "No space left on device")
        return real(out, gen, t)

    monkeypatch.setattr(run_store, "write_chunk", chunk)
    w = run_store.Writer(tmp_path)
    w.generation(1, table(1), {"generation": 1})
    w.flush()
    with pytest.raises(OSError, match="No space left"), w:     # raised by a later call or by close
        w.generation(2, table(2), {"generation": 2})
        w.generation(3, table(3), {"generation": 3})
    # the checkpoint is that of generation 1, beside its chunk only: a resume redoes 2 and 3
    assert [g for g, _ in run_store.chunks(tmp_path)] == [1]
    with open(tmp_path / run_store.CHECKPOINT, "rb") as f:
        assert pickle.load(f) == {"generation": 1}
