"""The campaign database: every finished run committed at once to SQLite (WAL)."""

from __future__ import annotations

import json
import math
import sqlite3
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ntsmc.campaign.models import model_vars
from ntsmc.campaign.runs import METRIC_COLUMNS, SUMMARY_METRICS, VERDICTS
from ntsmc.campaign.spec import SCENARIO_VARS, Campaign, parse_spec
from ntsmc.metrics import METRIC_NAMES

# --------------------------------------------------------------------------- store

_INPUT_TYPES = {k: ("INTEGER" if dom.kind == "bool" else "REAL") for k, (dom, _) in SCENARIO_VARS.items()}
RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("spec_hash", "TEXT NOT NULL"),
    ("sample", "INTEGER NOT NULL"),
    ("controller", "TEXT NOT NULL"),
    ("law", "TEXT NOT NULL"),
    *((k, t) for k, t in _INPUT_TYPES.items()),
    ("gains", "TEXT NOT NULL"),
    *((k, "REAL") for k in METRIC_COLUMNS + SUMMARY_METRICS),
    *((k, "INTEGER") for k in VERDICTS),
    ("status", "TEXT NOT NULL"),
    ("message", "TEXT"),
    ("runtime_s", "REAL"),
    ("cpu_s", "REAL"),
    ("worker", "TEXT"),
    ("session", "INTEGER"),
    ("finished", "TEXT"),
)
# columns that describe how a row was computed, not what: they differ between executions
VOLATILE_COLUMNS = ("runtime_s", "cpu_s", "worker", "session", "finished")

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS campaigns (
    spec_hash TEXT PRIMARY KEY, name TEXT, spec TEXT NOT NULL, created TEXT, updated TEXT);
CREATE TABLE IF NOT EXISTS sessions (
    session INTEGER PRIMARY KEY AUTOINCREMENT, spec_hash TEXT NOT NULL, started TEXT, executor TEXT,
    workers INTEGER, pending INTEGER, finished TEXT, completed INTEGER);
CREATE TABLE IF NOT EXISTS runs (
    {", ".join(f"{n} {t}" for n, t in RUN_COLUMNS)},
    PRIMARY KEY (spec_hash, sample, controller));
"""


# the rows of servo and chain campaigns (ntsmc.campaign.models): their inputs and per-joint metrics vary with the
# model, so they are JSON; the table is created with the first such campaign (an arm database keeps its schema)
MODEL_RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("spec_hash", "TEXT NOT NULL"),
    ("sample", "INTEGER NOT NULL"),
    ("controller", "TEXT NOT NULL"),
    ("law", "TEXT NOT NULL"),
    ("model", "TEXT NOT NULL"),
    ("inputs", "TEXT NOT NULL"),
    ("gains", "TEXT NOT NULL"),
    ("joint_metrics", "TEXT NOT NULL"),
    *((k, "REAL") for k in SUMMARY_METRICS),
    *((k, "INTEGER") for k in VERDICTS),
    ("status", "TEXT NOT NULL"),
    ("message", "TEXT"),
    ("runtime_s", "REAL"),
    ("cpu_s", "REAL"),
    ("worker", "TEXT"),
    ("session", "INTEGER"),
    ("finished", "TEXT"),
)
_MODEL_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS model_runs (
    {", ".join(f"{n} {t}" for n, t in MODEL_RUN_COLUMNS)},
    PRIMARY KEY (spec_hash, sample, controller));
"""


def flatten_model_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """A stored servo/chain row with its inputs and per-joint metrics spread into columns.

    Column order as the arm's rows: key, law, model, the drawn inputs (q0_1 … q0_n, qdot0_…, the model's
    parameters, friction as 0/1), gains, the per-joint metrics (<metric>_q<j>), then the campaign's columns.
    """

    inputs = json.loads(row["inputs"])
    metrics = json.loads(row["joint_metrics"])
    n = sum(1 for k in inputs if k.startswith("q0_"))
    out: dict[str, Any] = {k: row[k] for k in ("spec_hash", "sample", "controller", "law", "model")}
    for k in model_vars(row["model"]):
        v = inputs.get(k)
        out[k] = int(v) if isinstance(v, bool) else v
    out["gains"] = row["gains"]
    for j in range(1, n + 1):
        for m in METRIC_NAMES:
            out[f"{m}_q{j}"] = metrics.get(f"{m}_q{j}")
    for k, _ in MODEL_RUN_COLUMNS:
        if k not in out and k not in ("inputs", "joint_metrics") and k in row:
            out[k] = row[k]
    return out


def _is_sqlite(path: Path) -> bool:
    """Whether the file starts with SQLite's header (an empty file is a new database)."""
    with open(path, "rb") as f:
        head = f.read(16)
    return head == b"" or head == b"SQLite format 3\x00"


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class Store:
    """The SQLite file of one or more campaigns: tables campaigns, sessions, runs (one row per run).

    WAL journal: readers (export, summary, a test polling) never block the
    writer. Each row is committed on its own, so a killed process loses at
    most the runs that were still executing.
    """

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        """Open (or, with create, make) the database; ValueError for a file that is not a campaign database."""
        self.path = Path(path)
        if not create and not self.path.is_file():
            raise ValueError(f"{self.path}: no such campaign database")
        if self.path.is_file() and not _is_sqlite(self.path):
            raise ValueError(f"{self.path} is not a campaign database (not an SQLite file)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.conn = sqlite3.connect(self.path, timeout=60.0)
            self.conn.execute("PRAGMA journal_mode=WAL")
            # NORMAL: a commit survives the process being killed (not a power cut), without an fsync per row
            self.conn.execute("PRAGMA synchronous=NORMAL")
            tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            foreign = tables - {"campaigns", "sessions", "runs", "sqlite_sequence"}
            if foreign and not tables & {"campaigns", "runs"}:
                raise ValueError(
                    f"{self.path} is an SQLite database of something else (tables "
                    f"{', '.join(sorted(foreign))}), not a campaign database"
                )
            self.conn.executescript(_SCHEMA)
            self._add_metric_columns()
            self.conn.commit()
            self._models = "model_runs" in tables
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"{self.path} is not a usable campaign database: {exc}") from None

    def _add_metric_columns(self) -> None:
        """The metric columns a database made before a metric was added lacks, added empty (NULL in its old rows)."""
        have = {r[1] for r in self.conn.execute("PRAGMA table_info(runs)")}
        for name, kind in RUN_COLUMNS:
            if name not in have and kind == "REAL":
                self.conn.execute(f"ALTER TABLE runs ADD COLUMN {name} REAL")

    def _has_models(self) -> bool:
        """Whether the model_runs table exists (another connection may have created it since this one opened)."""
        if not self._models:
            q = "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'model_runs'"
            self._models = self.conn.execute(q).fetchone() is not None
        return self._models

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def register(self, campaign: Campaign) -> None:
        """Store (or update) the spec under its hash; the stored spec keeps the largest sample count."""
        h = campaign.spec_hash
        if campaign.model != "arm" and not self._models:
            self.conn.executescript(_MODEL_SCHEMA)
            self._models = True
        row = self.conn.execute("SELECT spec FROM campaigns WHERE spec_hash = ?", (h,)).fetchone()
        spec = campaign.to_spec()
        if row is not None:
            spec["samples"] = max(spec["samples"], json.loads(row[0])["samples"])
        self.conn.execute(
            "INSERT INTO campaigns (spec_hash, name, spec, created, updated) VALUES (?, ?, ?, ?, ?) "
            "ON CONFLICT(spec_hash) DO UPDATE SET name = excluded.name, spec = excluded.spec, updated = "
            "excluded.updated",
            (h, campaign.name, json.dumps(spec), _now(), _now()),
        )
        self.conn.commit()

    def campaign(self, spec_hash: str | None = None) -> Campaign:
        """The stored spec of `spec_hash`, or of the campaign last run in this file."""
        if spec_hash is None:
            row = self.conn.execute("SELECT spec_hash FROM sessions ORDER BY session DESC LIMIT 1").fetchone()
            row = row or self.conn.execute("SELECT spec_hash FROM campaigns ORDER BY updated DESC LIMIT 1").fetchone()
            if row is None:
                raise ValueError(f"{self.path} holds no campaign")
            spec_hash = row[0]
        got = self.conn.execute("SELECT spec FROM campaigns WHERE spec_hash = ?", (spec_hash,)).fetchone()
        if got is None:
            known = [r[0] for r in self.conn.execute("SELECT spec_hash FROM campaigns")]
            raise ValueError(
                f"spec hash must be one of {', '.join(known) or '(none)'} in {self.path}; got {spec_hash!r}"
            )
        return parse_spec(json.loads(got[0]))

    def done(self, spec_hash: str) -> set[tuple[int, str]]:
        out = {
            (int(s), str(c))
            for s, c in self.conn.execute("SELECT sample, controller FROM runs WHERE spec_hash = ?", (spec_hash,))
        }
        if self._has_models():
            q = "SELECT sample, controller FROM model_runs WHERE spec_hash = ?"
            out |= {(int(s), str(c)) for s, c in self.conn.execute(q, (spec_hash,))}
        return out

    def start_session(self, spec_hash: str, executor: str, workers: int, pending: int) -> int:
        cur = self.conn.execute(
            "INSERT INTO sessions (spec_hash, started, executor, workers, pending, completed) VALUES (?, ?, ?, ?, "
            "?, 0)",
            (spec_hash, _now(), executor, workers, pending),
        )
        self.conn.commit()
        return int(cur.lastrowid)

    def end_session(self, session: int, completed: int) -> None:
        self.conn.execute(
            "UPDATE sessions SET finished = ?, completed = ? WHERE session = ?", (_now(), completed, session)
        )
        self.conn.commit()

    def add(self, row: Mapping[str, Any], session: int) -> None:
        """Insert one finished run and commit. A second row for the same key is an error, never an overwrite."""
        self.add_many([row], session)

    def add_many(self, rows: list[Mapping[str, Any]], session: int) -> None:
        """Insert finished runs in one transaction and commit: all of them are stored, or none.

        A row whose key is already stored is an error (sqlite3.IntegrityError), never an overwrite.
        """
        finished = _now()
        arm = [r for r in rows if "model" not in r]
        other = [r for r in rows if "model" in r]
        if other and not self._models:
            self.conn.executescript(_MODEL_SCHEMA)
            self._models = True
        with self.conn:  # commits, or rolls back on an error
            self.conn.executemany(_INSERT, [[_sql_value(v) for v in _values(row, session, finished)] for row in arm])
            if other:
                self.conn.executemany(
                    _MODEL_INSERT,
                    [[_sql_value(v) for v in _values(r, session, finished, _MODEL_NAMES)] for r in other],
                )

    def rows(self, spec_hash: str | None = None) -> list[dict[str, Any]]:
        """The stored runs (of one campaign if given) in (spec_hash, sample, controller) order."""
        self.conn.row_factory = sqlite3.Row
        try:
            one = spec_hash is not None  # '' is a hash given (and matches nothing), not "all campaigns"
            q = (
                "SELECT * FROM runs"
                + (" WHERE spec_hash = ?" if one else "")
                + " ORDER BY spec_hash, sample, controller"
            )
            args = (spec_hash,) if one else ()
            out = [dict(r) for r in self.conn.execute(q, args)]
            if self._has_models():
                out += [
                    flatten_model_row(dict(r))
                    for r in self.conn.execute(q.replace("FROM runs", "FROM model_runs"), args)
                ]
                out.sort(key=lambda r: (r["spec_hash"], r["sample"], r["controller"]))
            return out
        finally:
            self.conn.row_factory = None


_NAMES = tuple(n for n, _ in RUN_COLUMNS)
_INSERT = f"INSERT INTO runs ({', '.join(_NAMES)}) VALUES ({', '.join('?' * len(_NAMES))})"


_MODEL_NAMES = tuple(n for n, _ in MODEL_RUN_COLUMNS)
_MODEL_INSERT = f"INSERT INTO model_runs ({', '.join(_MODEL_NAMES)}) VALUES ({', '.join('?' * len(_MODEL_NAMES))})"


def _values(row: Mapping[str, Any], session: int, finished: str, names: tuple[str, ...] = _NAMES) -> list[Any]:
    return [session if n == "session" else finished if n == "finished" else row.get(n) for n in names]


def _sql_value(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None  # SQLite has no inf/NaN literal semantics worth relying on; NULL = not measured
    return v
