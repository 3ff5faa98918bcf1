"""The results table of a sweep: ``sweep.csv`` and each run's ``row.json``.

A row is a dict: the point's varied ``values`` and one entry per column of
:data:`COLUMNS` (plus the run's ``key``, and ``details`` from its metric).
``sweep.csv`` has one line per run, the varied keys first, and is replaced
atomically whenever a row changes (:class:`Table`); ``row.json`` in a run's
folder keeps its row, so a restarted sweep can reuse it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

from ..atomic import replace_text

if TYPE_CHECKING:
    from .schema import Sweep, SweepRun

#: Columns of sweep.csv after the varied keys, in this order.
COLUMNS = ("point", "rep", "status", "reason", "error", "tolerance", "passed", "particles", "dimension",
           "steps", "sim_time", "max_cfl", "energy_drift", "wall_time", "compile_time",
           "particle_steps_per_second", "peak_rss_mib", "host", "run_dir")
#: Columns that depend on the machine and the moment, not on the run's inputs.
TIMING_COLUMNS = ("wall_time", "compile_time", "particle_steps_per_second", "peak_rss_mib", "host")


def format_value(v: Any) -> str:
    """A value as it appears in folder names and the CSV."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (int, str)):
        return str(v)
    return json.dumps(v, separators=(",", ":"))


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return format_value(v)


def csv_columns(keys: list[str]) -> list[str]:
    return list(keys) + list(COLUMNS)


def write_csv(path: Path, keys: list[str], rows: list[dict]) -> None:
    """sweep.csv, replaced atomically, so a reader (or a kill) never sees half a table."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(csv_columns(keys))
    for row in rows:
        w.writerow([_cell(row["values"].get(k)) if k in row["values"] else "" for k in keys]
                   + [_cell(row.get(c)) for c in COLUMNS])
    replace_text(path, buf.getvalue())


def read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """(varied keys, rows as dicts of strings) of a sweep.csv."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        cols = list(reader.fieldnames or [])
        rows = list(reader)
    return [c for c in cols if c not in COLUMNS], rows


def json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if hasattr(v, "tolist"):  # numpy arrays and scalars
        return json_safe(v.tolist())
    return v


def write_row_json(outdir: Path, row: dict) -> None:
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        replace_text(outdir / "row.json", json.dumps(json_safe(row), indent=1, default=str) + "\n")
    except OSError:
        pass


def read_row_json(path: Path) -> Optional[dict]:
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(row, dict):
        return None
    for k in ("error", "tolerance", "sim_time", "max_cfl", "energy_drift", "wall_time", "compile_time",
              "particle_steps_per_second", "peak_rss_mib"):
        if row.get(k) is None:
            row[k] = math.nan
    return row


def base_row(sweep: Sweep, r: SweepRun, status: str = "pending", reason: str = "") -> dict:
    return {"values": dict(r.values), "point": r.point, "rep": r.rep, "status": status, "reason": reason,
            "error": math.nan, "tolerance": math.nan, "passed": None, "particles": r.particles,
            "dimension": r.dimension, "steps": 0, "sim_time": math.nan, "max_cfl": math.nan,
            "energy_drift": math.nan, "wall_time": math.nan, "compile_time": math.nan,
            "particle_steps_per_second": math.nan, "peak_rss_mib": math.nan, "host": "",
            "run_dir": r.folder, "key": r.key}


class Table:
    """The rows of a running sweep; sweep.csv is rewritten whenever one changes."""

    def __init__(self, sweep: Sweep, folder: Path):
        self.sweep = sweep
        self.path = folder / "sweep.csv"
        self.rows = [base_row(sweep, r) for r in sweep.runs]
        self.running = 0

    def write(self) -> None:
        write_csv(self.path, self.sweep.keys, self.rows)

    def count(self, *statuses: str) -> int:
        return sum(r["status"] in statuses for r in self.rows)
