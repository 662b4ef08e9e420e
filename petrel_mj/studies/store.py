"""The results store: one SQLite file per study, one row per finished design.

Tables: ``meta`` (the study's name, the hash and JSON of its design-relevant content,
column names and units), ``designs`` (design_id PRIMARY KEY, status, error, one column
per design variable and per metric), ``timings`` (wall time and worker of each design,
kept apart so that ``designs`` is identical between runs). WAL journal; each design is
written in one transaction (BEGIN IMMEDIATE ... COMMIT), so a process killed at any
point leaves whole rows only, and the primary key makes a duplicate impossible. A lock
file (``flock``) beside the store's resolved path keeps a second runner off the same
store, whichever symbolic link names it; the kernel drops it when the holder dies,
however it dies. An existing store is checked on open (integrity, tables,
columns, meta, design ids) and refused with one line when it is damaged.
"""
from __future__ import annotations

import contextlib
import csv
import fcntl
import json
import math
import os
import sqlite3
import time
from pathlib import Path

from petrel_mj.atomic import atomic_open
from petrel_mj.studies.samplers import design_count
from petrel_mj.studies.spec import Study, StudyError, content_hash


def _q(name: str) -> str:
    """A column name for CREATE TABLE only, where a double-quoted token is always an identifier.
    Elsewhere SQLite reads a double-quoted name it does not find as a string literal, so
    queries never name columns: rows are read with ``SELECT *`` and written positionally,
    after :meth:`Store._verify` has checked the columns and their order."""
    return '"' + name.replace('"', '""') + '"'


def _encode(x):
    if isinstance(x, float) and math.isnan(x):
        return None
    return x


META_KEYS = ("name", "hash", "content", "variables", "metrics", "units", "created", "format")
META_JSON = ("content", "variables", "metrics", "units")
FORMAT = "1"
TIMINGS_COLUMNS = ["design_id", "elapsed_s", "worker", "finished"]
_CORRUPT_CODES = ("SQLITE_CORRUPT", "SQLITE_NOTADB")


class StoreCorrupt(StudyError):
    """The store file is damaged or does not have the layout of a study store."""


class Store:
    """Open (or create) the store of ``study`` at ``path``.

    An existing store is checked before it is used: ``PRAGMA integrity_check``, its tables
    and columns (those of ``study``, in order), readable meta JSON, design ids within
    [0, number of designs) and statuses ok/failed. A damaged store, and any SQLite error on
    it, is a :class:`StudyError` of one line naming the file."""

    def __init__(self, path, study: Study, *, resume: bool = False, overwrite: bool = False,
                 readonly: bool = False):
        self.path = Path(path)
        self.study = study
        self.readonly = readonly
        self.n_designs = design_count(study)
        self._lock = None
        self.conn = None
        if self.path.is_dir():
            raise StudyError(f"study store '{self.path}' is a directory; move it away or choose "
                             "another --output")
        if readonly:
            if not self.path.exists():
                raise StudyError(f"no store at {self.path}", study.source)
            try:
                with self._sqlite("open"):
                    uri = self.path.absolute().as_uri() + "?mode=ro"
                    self.conn = sqlite3.connect(uri, uri=True, isolation_level=None)
                    self._verify(require=True)
            except BaseException:
                self.close()
                raise
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # the lock sits beside the file the path resolves to, so that a symbolic link to
            # a store (or through a linked folder) takes the same lock as the store itself
            real = self.path.resolve()
            self._lock = open(real.with_name(real.name + ".lock"), "w")  # noqa: SIM115 - held
        except OSError as exc:
            raise StudyError(f"cannot write the store {self.path}: {exc.strerror or exc}",
                             study.source) from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise StudyError(f"another run is using the store {self.path}", study.source) from None
        try:
            if overwrite:
                for suffix in ("", "-wal", "-shm", "-journal"):  # the store a link names
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(str(real) + suffix)
            existed = self.path.exists()
            with self._sqlite("open"):
                self.conn = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
                self.conn.execute("PRAGMA journal_mode=WAL")
                self.conn.execute("PRAGMA synchronous=NORMAL")
                has_meta = self._verify(require=False)
                if has_meta and not resume:
                    raise StudyError(f"{self.path} already holds {self.count()} designs of study "
                                     f"'{study.name}'; pass --resume to continue it, or --overwrite "
                                     "to start again", study.source)
                if not has_meta:
                    if existed and self._tables():
                        raise StudyError(f"{self.path} exists and is not a study store", study.source)
                    self._create()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ errors
    def _hint(self) -> str:
        return "move it away" if self.readonly else "move it away, or start again with --overwrite"

    def corrupt(self, reason: str) -> StoreCorrupt:
        return StoreCorrupt(f"study store '{self.path}' is corrupt: {reason}; {self._hint()}")

    @contextlib.contextmanager
    def _sqlite(self, doing: str):
        """SQLite errors as one line naming the store: damage as :meth:`corrupt`, the rest
        (locked, disk full, no permission) as what could not be done."""
        try:
            yield
        except sqlite3.Error as exc:
            text = str(exc) or type(exc).__name__
            damaged = getattr(exc, "sqlite_errorname", None) in _CORRUPT_CODES or (
                isinstance(exc, sqlite3.DatabaseError)
                and any(w in text for w in ("malformed", "not a database", "corrupt")))
            if damaged:
                raise self.corrupt(text) from None
            raise StudyError(f"cannot {doing} the study store '{self.path}': {text}") from None

    # ------------------------------------------------------------------ schema
    def _tables(self) -> set:
        return {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = ?", ("table",))}

    def _columns_of(self, table: str) -> list[str]:
        return [r[0] for r in self.conn.execute("SELECT name FROM pragma_table_info(?) ORDER BY cid", (table,))]

    def _create(self):
        s = self.study
        var_cols = ", ".join(f"{_q(v)}" for v in s.variable_names)  # no affinity: choices keep type
        met_cols = ", ".join(f"{_q(m)} REAL" for m in s.metric_columns)
        meta = {"name": s.name, "hash": s.hash, "content": json.dumps(s.design_content(), sort_keys=True),
                "variables": json.dumps(s.variable_names), "metrics": json.dumps(s.metric_columns),
                "units": json.dumps(s.units), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "format": FORMAT}
        with self.transaction():
            self.conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            self.conn.execute(f"CREATE TABLE designs (design_id INTEGER PRIMARY KEY, "
                              f"status TEXT NOT NULL CHECK (status IN ('ok', 'failed')), error TEXT, "
                              f"{var_cols}, {met_cols})")
            self.conn.execute("CREATE TABLE timings (design_id INTEGER PRIMARY KEY, elapsed_s REAL, "
                              "worker TEXT, finished REAL)")
            self.conn.executemany("INSERT INTO meta VALUES (?, ?)", sorted(meta.items()))

    def _verify(self, require: bool) -> bool:
        """Check an existing store (see the class); False if it has no meta table (new)."""
        problems = [str(r[0]) for r in self.conn.execute("PRAGMA integrity_check(1)")]
        if problems != ["ok"]:
            text = " ".join(" ".join(problems).replace("*** in database main ***", "").split())
            raise self.corrupt(f"integrity check: {text[:200]}")
        tables = self._tables()
        if "meta" not in tables:
            if require:
                raise StudyError(f"{self.path} is not a study store", self.study.source)
            return False
        missing = [t for t in ("designs", "timings") if t not in tables]
        if missing:
            raise self.corrupt(f"table {', '.join(missing)} is missing")
        if self._columns_of("meta") != ["key", "value"]:
            raise self.corrupt("table meta does not have the columns key, value")
        meta = dict(self.conn.execute("SELECT key, value FROM meta"))
        absent = [k for k in META_KEYS if not isinstance(meta.get(k), str)]
        if absent:
            raise self.corrupt(f"meta has no {', '.join(absent)}")
        if meta["format"] != FORMAT:
            raise self.corrupt(f"meta format is {meta['format']!r}, this version reads {FORMAT!r}")
        parsed = {}
        for key in META_JSON:
            try:
                parsed[key] = json.loads(meta[key])
            except ValueError as exc:
                raise self.corrupt(f"meta '{key}' is not valid JSON ({exc})") from None
        names = (parsed["variables"], parsed["metrics"])
        if not all(isinstance(x, list) and all(isinstance(c, str) for c in x) for x in names):
            raise self.corrupt("meta 'variables' and 'metrics' must be lists of column names")
        self._check_columns("designs", ["design_id", "status", "error"] + names[0] + names[1])
        self._check_columns("timings", TIMINGS_COLUMNS)
        if meta["hash"] != self.study.hash:
            old = parsed["content"] if isinstance(parsed["content"], dict) else {}
            new = self.study.design_content()
            changed = sorted(k for k in set(old) | set(new)
                             if content_hash({"x": old.get(k)}) != content_hash({"x": new.get(k)}))
            raise StudyError(f"the store {self.path} was made from a different version of this study "
                             f"(changed: {', '.join(changed) or 'format'}); its results cannot be "
                             "resumed: use --overwrite to start again, or another --output",
                             self.study.source)
        self._check_columns("designs", self.columns())  # the same content hash: the same names
        stray = self.conn.execute("SELECT design_id FROM designs WHERE design_id < 0 OR design_id >= ? "
                                  "ORDER BY design_id LIMIT 1", (self.n_designs,)).fetchone()
        if stray is not None:
            raise self.corrupt(f"design id {stray[0]} is outside [0, {self.n_designs})")
        bad = self.conn.execute("SELECT design_id FROM designs WHERE status IS NULL OR status NOT IN (?, ?) "
                                "ORDER BY design_id LIMIT 1", ("ok", "failed")).fetchone()
        if bad is not None:
            raise self.corrupt(f"design {bad[0]} has a status other than ok or failed")
        return True

    def _check_columns(self, table: str, expected: list[str]):
        got = self._columns_of(table)
        if got != expected:
            lost = [c for c in expected if c not in got]
            extra = [c for c in got if c not in expected]
            what = "; ".join(filter(None, [f"column {', '.join(lost)} missing" if lost else "",
                                           f"unexpected column {', '.join(extra)}" if extra else ""]))
            raise self.corrupt(f"table {table}: {what or 'columns out of order'}")

    # ------------------------------------------------------------------ rows
    @contextlib.contextmanager
    def transaction(self):
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            with contextlib.suppress(sqlite3.Error):
                self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    def insert(self, design_id: int, values: dict, result: dict):
        """Write one finished design (and its timing) in one transaction."""
        s = self.study
        row = [int(design_id), result["status"], result.get("error")]
        row += [_encode(values[v]) for v in s.variable_names]
        row += [_encode(float(result["metrics"][m])) for m in s.metric_columns]
        sql = f"INSERT INTO designs VALUES ({', '.join('?' for _ in row)})"  # columns checked on open
        with self._sqlite("write to"), self.transaction():
            self.conn.execute(sql, row)
            self.conn.execute("INSERT OR REPLACE INTO timings VALUES (?, ?, ?, ?)",
                              (int(design_id), result.get("elapsed_s"), result.get("worker"), time.time()))

    def done_ids(self) -> set[int]:
        with self._sqlite("read"):
            return {r[0] for r in self.conn.execute("SELECT design_id FROM designs")}

    def count(self) -> int:
        with self._sqlite("read"):
            return self.conn.execute("SELECT COUNT(*) FROM designs").fetchone()[0]

    def failed(self) -> int:
        with self._sqlite("read"):
            return self.conn.execute("SELECT COUNT(*) FROM designs WHERE status = ?", ("failed",)).fetchone()[0]

    def failures(self) -> list[dict]:
        """The failed designs in id order: design_id, values (by variable name) and error."""
        names = self.study.variable_names
        columns = self.columns()
        with self._sqlite("read"):
            cur = self.conn.execute("SELECT * FROM designs WHERE status = ? ORDER BY design_id",
                                    ("failed",))
            if [d[0] for d in cur.description] != columns:
                raise self.corrupt(f"table designs has the columns "
                                   f"{', '.join(d[0] for d in cur.description)}")
            rows = [dict(zip(columns, r)) for r in cur]
        return [{"design_id": r["design_id"], "error": r["error"],
                 "values": {n: r[n] for n in names}} for r in rows]

    def columns(self) -> list[str]:
        return ["design_id", "status", "error"] + self.study.variable_names + self.study.metric_columns

    def rows(self) -> list[tuple]:
        """All designs in id order, as stored (NULL metrics as None)."""
        with self._sqlite("read"):
            cur = self.conn.execute("SELECT * FROM designs ORDER BY design_id")
            names = [d[0] for d in cur.description]
            if names != self.columns():
                raise self.corrupt(f"table designs has the columns {', '.join(names)}")
            return [tuple(r) for r in cur]

    def records(self) -> list[dict]:
        """All designs in id order as dicts; NULL metrics read as NaN, choices as given."""
        names = self.columns()
        choice = {v.name: v.choices for v in self.study.variables if not v.is_range}
        out = []
        for row in self.rows():
            rec = dict(zip(names, row))
            for m in self.study.metric_columns:
                if rec[m] is None:
                    rec[m] = math.nan
            for name, choices in choice.items():
                rec[name] = next((c for c in choices if c == rec[name]), rec[name])
            out.append(rec)
        return out

    def close(self):
        with contextlib.suppress(Exception):
            self.conn.close()
        if self._lock is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._lock, fcntl.LOCK_UN)
                self._lock.close()
            self._lock = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def format_value(x) -> str:
    """CSV text of a value: repr for floats (round-trips exactly), empty for missing."""
    if x is None:
        return ""
    if isinstance(x, float):
        return repr(x)
    if isinstance(x, bool):
        return "true" if x else "false"
    return str(x)


def write_csv_atomic(path: Path, header: list[str], rows) -> Path:
    """Write a CSV through a temporary file and a rename: a reader never sees half a file."""
    path = Path(path)
    with atomic_open(path, "w", newline="") as handle:
        w = csv.writer(handle, lineterminator="\n")
        w.writerow(header)
        for row in rows:
            w.writerow([format_value(x) for x in row])
    return path
