"""The files of an optimisation run (OUTPUTS.md `hdopt optimise`), every one written atomically.

A run folder holds, while it runs, `checkpoint.pkl` (the state after the last finished generation) and
`chunks/gen_NNNNNN.parquet` (the evaluations of each generation); at the end the chunks are streamed, one
at a time, into `evaluations.parquet` (pyarrow ParquetWriter) and `evaluations.csv`, so memory stays bounded
by one generation however long the run. A file is written to a temporary name beside it and renamed, so a
run killed at any moment leaves each file either absent, or old, or new, never partial; the temporaries a
kill leaves behind (`.NAME.*.tmp`) are removed when the run resumes.
"""
from __future__ import annotations

import os
import pickle
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..io.results import atomic_write
from .evaluator import OK, BatchResult

CHUNKS = "chunks"
CHECKPOINT = "checkpoint.pkl"
PREVIOUS = "checkpoint.prev.pkl"      # the checkpoint before the last: where the last is damaged
_CHUNK = re.compile(r"^gen_(\d{6})\.parquet$")
FLOAT_FORMAT = "%.12g"


def constraint_column(name: str) -> str:
    return f"g_{name}"


def schema(objectives: list[str], constraints: list[str], variables=("rho_a", "rho_f", "gamma_deg")) -> pa.Schema:
    """Columns of evaluations.parquet: ids, variables, status, every objective, constraint and its value."""
    fields = [("eval_id", pa.int64()), ("generation", pa.int32()), *((v, pa.float64()) for v in variables),
              ("valid", pa.bool_()), ("feasible", pa.bool_()), ("status", pa.string()),
              ("rule", pa.string()), ("error", pa.string())]
    fields += [(n, pa.float64()) for n in objectives]
    fields += [(n, pa.float64()) for n in constraints if n not in objectives]
    fields += [(constraint_column(n), pa.float64()) for n in constraints]
    fields += [("cv", pa.float64())]
    return pa.schema(fields)


def constraint_values(G: np.ndarray, constraints: dict[str, float], senses: dict[str, str]) -> dict[str, np.ndarray]:
    """The metric behind each constraint from G (G = bound - value for 'max' metrics, value - bound for 'min')."""
    out = {}
    for j, (name, bound) in enumerate(constraints.items()):
        out[name] = bound - G[:, j] if senses[name] == "max" else G[:, j] + bound
    return out


def evaluation_table(r: BatchResult, X: np.ndarray, generation: int, objectives: list[str],
                     constraints: dict[str, float], senses: dict[str, str],
                     variables=("rho_a", "rho_f", "gamma_deg")) -> pa.Table:
    """One row per design of a BatchResult, in the columns of `schema`."""
    n = len(r)
    ok = np.array([s == OK for s in r.status], dtype=bool)
    G = r.G.reshape(n, len(constraints))
    cv = np.where(ok, np.clip(G, 0.0, None).sum(axis=1), np.nan)
    feasible = ok & (cv <= 0.0)
    cols: dict = {"eval_id": r.ids.astype(np.int64), "generation": np.full(n, generation, dtype=np.int32),
                  **{v: X[:, j] for j, v in enumerate(variables)}, "valid": ok, "feasible": feasible,
                  "status": list(r.status), "rule": list(r.rule), "error": list(r.error)}
    for j, name in enumerate(objectives):
        cols[name] = r.F[:, j]
    values = constraint_values(G, constraints, senses)
    for name in constraints:
        if name not in objectives:
            cols[name] = values[name]
    for j, name in enumerate(constraints):
        cols[constraint_column(name)] = G[:, j]
    cols["cv"] = cv
    return pa.table(cols, schema=schema(objectives, list(constraints), variables))


def _write_parquet(path: Path, table: pa.Table) -> None:
    atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def chunk_path(out: Path, generation: int) -> Path:
    return Path(out) / CHUNKS / f"gen_{generation:06d}.parquet"


def write_chunk(out: Path, generation: int, table: pa.Table) -> Path:
    path = chunk_path(out, generation)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_parquet(path, table)
    return path


def chunks(out: Path) -> list[tuple[int, Path]]:
    """(generation, path) of every chunk file, in generation order."""
    folder = Path(out) / CHUNKS
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := _CHUNK.match(p.name))]
    return sorted(found)


def clean(out: Path, after_generation: int) -> None:
    """Remove what a killed run leaves: temporaries, and chunks of generations after the checkpoint."""
    for folder in (Path(out), Path(out) / CHUNKS):
        if folder.is_dir():
            for p in folder.iterdir():
                if p.name.startswith(".") and p.name.endswith(".tmp"):
                    p.unlink(missing_ok=True)
    for gen, p in chunks(out):
        if gen > after_generation:
            p.unlink(missing_ok=True)


def assemble(out: Path, table_schema: pa.Schema) -> int:
    """Stream the chunks into evaluations.parquet and evaluations.csv (one chunk in memory at a time);
    returns the number of rows."""
    out = Path(out)
    parts = [p for _, p in chunks(out)]
    rows = 0

    def parquet(tmp: str) -> None:
        nonlocal rows
        with pq.ParquetWriter(tmp, table_schema) as writer:
            for p in parts:
                t = pq.read_table(p, schema=table_schema)
                writer.write_table(t)
                rows += t.num_rows

    def csv(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            pd.DataFrame({name: pd.Series(dtype=object) for name in table_schema.names}).to_csv(f, index=False)
            for p in parts:
                pq.read_table(p, schema=table_schema).to_pandas().to_csv(
                    f, index=False, header=False, float_format=FLOAT_FORMAT)

    atomic_write(out / "evaluations.parquet", parquet)
    atomic_write(out / "evaluations.csv", csv)
    return rows


def checkpoint_bytes(state: dict) -> bytes:
    """pickle, or cloudpickle where pymoo keeps decorated local functions (NSGA-III's tournament
    comparison) that pickle cannot name; either reads back with pickle.load. The algorithm's `off`, the
    offspring of the generation just told (already in its population; pymoo's ask and tell never read
    it, only its videos do), is left out: it is a third of the pickle's time (10 ms at pop 400)."""
    alg = state.get("algorithm")
    off = getattr(alg, "off", None)
    if off is not None:
        alg.off = None
    try:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, AttributeError, TypeError):
        import cloudpickle

        return cloudpickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    finally:
        if off is not None:
            alg.off = off


def write_checkpoint(out: Path, data: bytes) -> None:
    """checkpoint.pkl, atomically; the one it replaces stays as checkpoint.prev.pkl (`load_checkpoint` falls
    back to it). At every moment checkpoint.pkl is a whole file: the old one is linked to the previous
    name before the new one replaces it."""
    out = Path(out)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())

    if (out / CHECKPOINT).exists():
        link = out / f".{PREVIOUS}.tmp"
        link.unlink(missing_ok=True)
        os.link(out / CHECKPOINT, link)
        os.replace(link, out / PREVIOUS)
    atomic_write(out / CHECKPOINT, write)


class Writer:
    """Writes a run's generation files in a background thread, in the order given, while the next
    generation is evaluated: the files are each atomic as before, and a generation's checkpoint is
    written only once its chunk is on disk, so a run killed at any moment resumes from its last
    checkpoint as before. What is given is already immutable (a pyarrow table, the checkpoint's bytes).
    A failed write stops the writing of every later generation (a checkpoint never gets ahead of a
    missing chunk) and is raised by the next call; `close` waits for every write."""

    def __init__(self, out: Path):
        from concurrent.futures import ThreadPoolExecutor

        self.out = Path(out)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hdopt-writer")
        self._pending: list = []
        self._failed: BaseException | None = None

    def _write(self, generation: int, table: pa.Table, data: bytes) -> None:
        if self._failed is not None:
            return                                # after a failed generation nothing more is written
        try:
            write_chunk(self.out, generation, table)
            write_checkpoint(self.out, data)
        except BaseException as exc:
            self._failed = exc
            raise

    def _raise_failed(self, wait: bool) -> None:
        still = []
        for fut in self._pending:
            if wait or fut.done():
                fut.result()                      # raises the write's error
            else:
                still.append(fut)
        self._pending = still

    def generation(self, generation: int, table: pa.Table, state: dict) -> None:
        """The chunk of a finished generation, then the checkpoint of the state after it (pickled now)."""
        self._raise_failed(wait=False)
        self._pending.append(self._pool.submit(self._write, generation, table, checkpoint_bytes(state)))

    def flush(self) -> None:
        self._raise_failed(wait=True)

    def close(self) -> None:
        try:
            self.flush()
        finally:
            self._pool.shutdown(wait=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def has_checkpoint(out: Path) -> bool:
    return (Path(out) / CHECKPOINT).exists() or (Path(out) / PREVIOUS).exists()


def load_checkpoint(out: Path, notes: list | None = None) -> dict | None:
    """The state of the run's last checkpoint; where checkpoint.pkl is cut short or damaged (a full disk,
    an interrupted copy), the previous one (checkpoint.prev.pkl, a generation earlier), copied back into
    place, with a note saying so. Raises the first file's error where neither reads."""
    out = Path(out)
    if not has_checkpoint(out):
        return None
    try:
        with open(out / CHECKPOINT, "rb") as f:
            return pickle.load(f)  # noqa: S301 - the run's own file
    except Exception as exc:  # noqa: BLE001 - any unreadable or missing pickle: try the previous one
        if not (out / PREVIOUS).exists():
            raise
        first = exc
    try:
        with open(out / PREVIOUS, "rb") as f:
            state = pickle.load(f)  # noqa: S301 - the run's own file
    except Exception:  # noqa: BLE001
        raise first from None
    data = (out / PREVIOUS).read_bytes()
    atomic_write(out / CHECKPOINT, lambda tmp: Path(tmp).write_bytes(data))
    if notes is not None:
        notes.append(f"{CHECKPOINT} could not be read ({type(first).__name__}: {first}); continuing from the "
                     f"previous checkpoint ({PREVIOUS}, generation {state.get('generation')})")
    return state


def write_frame_csv(path: Path, frame: pd.DataFrame) -> None:
    atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False, float_format=FLOAT_FORMAT))
