"""A sweep's table on disk: ``rows.jsonl`` (one JSON row per finished case, appended and
flushed as each case finishes), ``sweep.parquet`` (the rows consolidated, by case_id) and
``manifest.json`` (what the rows are of: the sweep's and the case's sha256, which ``--resume``
checks).

A killed sweep leaves at most a half line at the end of ``rows.jsonl`` (a SIGKILL during the
write; Ctrl-C waits for the line): reading drops it, and the next append starts on a new line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from planner.errors import InputError
from planner.interrupts import append_line, atomic_path, write_text
from planner.jsonio import dumps
from planner.version import __version__

ROWS, PARQUET, MANIFEST, REPORT = "rows.jsonl", "sweep.parquet", "manifest.json", "sweep.md"
RUN_COLUMNS = ("status", "error", "warm_start_from", "intervals", "refined", "refinements",
               "iterations", "solve_time_s", "replay_time_s", "warm_start_time_s",
               "case_time_s", "build_time_s", "duration", "ipopt_status", "failed_checks")
GROUPS = ("objective.", "metrics.", "verification.")
IDENTITY = ("sweep_sha256", "case_sha256", "urdf_sha256")


def columns(rows: list[dict[str, Any]], keys: list[str]) -> list[str]:
    """The table's columns in order: case_id, the varied keys, the run's columns, then the
    objective terms, metrics and checks in the order the rows first show them."""
    fixed = ["case_id", *keys, *RUN_COLUMNS]
    seen = {name: None for row in rows for name in row if name not in fixed}
    grouped = [name for prefix in GROUPS for name in seen if name.startswith(prefix)]
    rest = [name for name in seen if name not in grouped]
    return [*fixed, *grouped, *rest]


def to_table(rows: list[dict[str, Any]], keys: list[str]) -> pa.Table:
    """The rows as an Arrow table sorted by case_id (a column missing from a row is null)."""
    rows = sorted(rows, key=lambda row: row["case_id"])
    names = columns(rows, keys)
    return pa.table({name: _column([row.get(name) for row in rows]) for name in names})


def _column(values: list[Any]) -> pa.Array:
    """An Arrow column; numbers that mix ints and floats as floats."""
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        if all(v is None or isinstance(v, (int, float)) for v in values):
            return pa.array([None if v is None else float(v) for v in values])
        return pa.array([None if v is None else json.dumps(v) for v in values])


def write_parquet(table: pa.Table, path: Path) -> Path:
    with atomic_path(path) as temporary:
        pq.write_table(table, temporary)
    return path


CLUSTER_FAILURE = "the task failed on the cluster"  # a row's error when Dask lost the task


def lost(row: dict[str, Any]) -> bool:
    """A row of a task the cluster lost (its worker died, ...): ``--resume`` runs it again."""
    return str(row.get("error") or "").startswith(CLUSTER_FAILURE)


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The finished rows of a ``rows.jsonl`` (the first row of each case_id, or its last if
    the cluster lost the earlier tasks; a half line that a kill left at the end dropped, and
    cut from the file so that appending starts afresh)."""
    if not path.is_file():
        return []
    data = path.read_bytes()
    whole = data[:data.rfind(b"\n") + 1]
    if len(whole) != len(data):
        with path.open("r+b") as handle:
            handle.truncate(len(whole))
    rows: dict[int, dict] = {}
    for number, line in enumerate(whole.decode("utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            case_id = int(row["case_id"])
        except (ValueError, KeyError, TypeError):
            raise InputError(f"line {number} is not a row of a sweep", file=str(path)) from None
        if case_id not in rows or lost(rows[case_id]):
            rows[case_id] = row
    return list(rows.values())


class RowLog:
    """``rows.jsonl``, appended a whole line per finished case."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.handle = path.open("a", encoding="utf-8")

    def append(self, row: dict[str, Any]) -> None:
        append_line(self.handle, dumps(row, indent=None))

    def close(self) -> None:
        self.handle.close()


def manifest(sweep, urdf_sha256: str | None) -> dict[str, Any]:
    return {"sweep": sweep.label, "case": str(sweep.case_path), "cases": len(sweep.cases),
            "keys": sweep.keys, "mode": sweep.mode, "warm_start": sweep.warm_start,
            "sweep_sha256": sweep.sweep_sha256, "case_sha256": sweep.case_sha256,
            "urdf_sha256": urdf_sha256, "planner": __version__}


def check_resume(out: Path, expected: dict[str, Any], *, resume: bool) -> None:
    """Refuse to mix rows of two sweeps: without ``resume``, a folder that has rows; with it, a
    folder whose manifest names another sweep file, case or URDF (sha256)."""
    path = out / MANIFEST
    has_rows = (out / ROWS).is_file() and (out / ROWS).stat().st_size > 0
    if not resume:
        if has_rows:
            raise InputError(f"already holds a sweep's {ROWS}: --resume continues it, or choose "
                             "another --out", file=str(out))
        return
    if not path.is_file():
        if has_rows:
            raise InputError(f"has {ROWS} but no {MANIFEST}: not a sweep to resume",
                             file=str(out))
        return
    try:
        recorded = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        raise InputError("is not a sweep's manifest", file=str(path)) from None
    what = {"sweep_sha256": "the sweep file", "case_sha256": "the case file",
            "urdf_sha256": "the URDF"}
    for key in IDENTITY:
        if recorded.get(key) != expected[key]:
            raise InputError(f"{what[key]} changed since this sweep started (sha256 differs): "
                             "start a new --out", file=str(path), field=key)


def read_manifest(out: Path) -> dict[str, Any]:
    """The folder's manifest ({} when it has none or it cannot be read)."""
    try:
        return json.loads((out / MANIFEST).read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def write_manifest(out: Path, content: dict[str, Any]) -> None:
    write_text(out / MANIFEST, dumps(content) + "\n")
