"""The output directory of a sweep.

```
DIR/spec.json                 the validated spec; a rerun with another spec is refused
DIR/scenarios/<id>.json       one row per finished scenario, written atomically on arrival
DIR/results.parquet           every row of the spec, in grid order (pyarrow)
```

A row file is written to a temporary file in the same directory and moved into place with
``os.replace``, so a crash or Ctrl-C leaves either the whole row or none; a rerun skips the
scenarios whose row exists (ok or failed: delete a row file to run that scenario again).
Numbers are JSON floats (exact round trip); NaN is stored as ``null``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import SweepError
from ..output_paths import prepare_output_dir
from .scenario import METRICS
from .spec import NUMBER_DEFAULTS

SPEC_FILE = "spec.json"
RESULTS_FILE = "results.parquet"
SCENARIO_DIR = "scenarios"
SPEC_FORMAT = 1

TEXT_COLUMNS = ("scenario_id", "objective", "body_region", "governor", "objective_point",
                "controller_params", "robot", "status", "error")
NUMBER_COLUMNS = ("human_x", "human_y", "human_z", *NUMBER_DEFAULTS, *METRICS)
SCHEMA = pa.schema([(name, pa.string()) for name in TEXT_COLUMNS]
                   + [(name, pa.float64()) for name in NUMBER_COLUMNS])


class ResultStore:
    """Rows of one sweep under ``out_dir`` (created if needed)."""

    def __init__(self, out_dir: str | Path):
        self.root = prepare_output_dir(out_dir, "--out")
        self.scenario_dir = self.root / SCENARIO_DIR
        self.scenario_dir.mkdir(exist_ok=True)

    @property
    def results_path(self) -> Path:
        return self.root / RESULTS_FILE

    def claim(self, canonical_spec: dict) -> None:
        """Record the spec, or check that the directory holds this same spec.

        Raises:
            SweepError: the directory belongs to a different spec (one line).
        """
        document = {"format": SPEC_FORMAT, "spec": canonical_spec}
        path = self.root / SPEC_FILE
        if path.exists():
            try:
                stored = json.loads(path.read_text())
            except (OSError, ValueError):
                stored = None
            if stored != document:
                raise SweepError(f"--out {self.root} holds a different sweep ({path} differs from "
                                 "this scenario file); give a new --out or use the same file")
            return
        _write_atomically(path, json.dumps(document, indent=1) + "\n")

    def row_path(self, scenario_id: str) -> Path:
        return self.scenario_dir / f"{scenario_id}.json"

    def finished_ids(self) -> set:
        """Ids whose row file exists and reads back (a damaged file counts as not run)."""
        return {path.stem for path in self.scenario_dir.glob("*.json") if _read_row(path) is not None}

    def write_row(self, row: dict) -> None:
        """One finished scenario, atomically (NaN as null)."""
        clean = {key: (None if isinstance(value, float) and math.isnan(value) else value)
                 for key, value in row.items()}
        _write_atomically(self.row_path(row["scenario_id"]),
                          json.dumps(clean, sort_keys=True, allow_nan=False) + "\n")

    def read_row(self, scenario_id: str) -> dict | None:
        return _read_row(self.row_path(scenario_id))

    def write_results(self, scenario_ids) -> pa.Table:
        """``results.parquet`` from the rows of ``scenario_ids`` (in that order), atomically.

        Raises:
            SweepError: a row is missing (the sweep did not finish).
        """
        rows = []
        for scenario_id in scenario_ids:
            row = self.read_row(scenario_id)
            if row is None:
                raise SweepError(f"scenario {scenario_id} has no row in {self.scenario_dir}")
            rows.append(row)
        table = rows_to_table(rows)
        fd, tmp = tempfile.mkstemp(prefix=".results-", suffix=".parquet", dir=self.root)
        os.close(fd)
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, self.results_path)
        except BaseException:
            os.unlink(tmp)
            raise
        return table


def rows_to_table(rows: list[dict]) -> pa.Table:
    """Rows (dicts, None or NaN for missing numbers) as a table with ``SCHEMA``."""
    columns = {}
    for name in TEXT_COLUMNS:
        columns[name] = [str(row.get(name) or "") for row in rows]
    for name in NUMBER_COLUMNS:
        columns[name] = [math.nan if row.get(name) is None else float(row[name]) for row in rows]
    return pa.table(columns, schema=SCHEMA)


def _read_row(path: Path) -> dict | None:
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(row, dict) or row.get("scenario_id") != path.stem:
        return None
    return {key: (math.nan if value is None and key in NUMBER_COLUMNS else value)
            for key, value in row.items()}


def _write_atomically(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)   # no fsync: os.replace alone is atomic against a killed process
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
