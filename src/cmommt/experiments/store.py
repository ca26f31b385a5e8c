"""The SQLite results store of a sweep: one row per finished run (or, for ``fig2``, solve).

Durability rules, and why:

* WAL journal mode, autocommit: every row is its own transaction, committed the moment
  the parent process receives it.  A sweep killed at any instant (even SIGKILL) loses at
  most the runs that were still being computed; a committed row survives.
* A ``UNIQUE`` key on the run's identity plus ``INSERT OR IGNORE``: a run is never
  stored twice, whatever order resumed and killed sweeps interleave in.
* Only the parent process writes (workers return rows), so there is one writer and
  worker crashes cannot corrupt the file.
* The ``meta`` table pins the experiment definition (its JSON and hash).  Opening a store
  with a different definition is refused *before* anything is written, by a read-only
  check (:func:`check_store`).

Tables
------
``meta(key, value)``
    ``schema``, ``experiment``, ``definition_hash``, ``definition``, ``created_version``.
``runs``
    one simulation run: experiment, controller, controller_params (JSON of the effective
    parameters), n_robots, n_targets, work_radius, overrides (canonical JSON of the
    point's scenario overrides, ``{}`` for none), steps, run_index, seed, a_metric,
    wall_time [s], cpu_time [s] (the worker's process time of the run), solver_calls,
    solve_time_median [s], solve_time_max [s], time_limit_hits, package_version,
    definition_hash, finished_at (UTC ISO time).
``solves``
    one MILP solve of the ``fig2`` study: backend, horizon, n_robots, n_targets,
    sample_index, seed, status, objective, solve_time [s], package_version,
    definition_hash, finished_at.
``bounds``
    the static A-metric bound of one scenario (:mod:`cmommt.analysis.bound`), keyed by
    the scenario fields that determine its target trajectory (seed, n_robots, n_targets,
    work_radius, steps, dt, start_square, target_max_speed, turn_probability,
    max_turn_angle_deg, observation_range) and the method (``exact``, the static bound,
    or ``proven``, an upper bound on it; :data:`~cmommt.analysis.bound.BOUND_METHODS`):
    a_bound, compute_time [s], milp_calls, package_version, definition_hash (of the sweep
    that computed it), finished_at.  Every controller, rerun and scenario override that
    leaves the targets alone shares its row.

Migrations
----------
A store is brought to the current schema (:data:`SCHEMA_VERSION`) the next time it is
opened for writing, in one transaction: tables it lacks are created empty (``bounds``
came after the first stores), and a table whose key gained a column (schema 2: the runs'
``overrides``, the bounds' ``method``) is rebuilt with every row copied and the new
columns at their :data:`DEFAULTS` (``{}``: no overrides; ``exact``: the only bound there
was).  Reading never migrates: :meth:`ResultStore.rows` and :meth:`ResultStore.keys` of
an older store fill the missing columns with the same defaults, so a committed store
reads, resumes and verifies as it did.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from cmommt.analysis.bound import TRAJECTORY_FIELDS
from cmommt.errors import UsageError

SCHEMA_VERSION = "2"
_INTEGER_FIELDS = ("seed", "n_robots", "n_targets", "steps")

#: Columns of each data table, in order, and the subset forming its unique key.
TABLES: dict[str, tuple[tuple[str, str], ...]] = {
    "runs": (
        ("experiment", "TEXT NOT NULL"), ("controller", "TEXT NOT NULL"),
        ("controller_params", "TEXT NOT NULL"), ("n_robots", "INTEGER NOT NULL"),
        ("n_targets", "INTEGER NOT NULL"), ("work_radius", "REAL NOT NULL"),
        ("overrides", "TEXT NOT NULL DEFAULT '{}'"),
        ("steps", "INTEGER NOT NULL"), ("run_index", "INTEGER NOT NULL"),
        ("seed", "INTEGER NOT NULL"), ("a_metric", "REAL NOT NULL"),
        ("wall_time", "REAL"), ("cpu_time", "REAL"), ("solver_calls", "INTEGER"), ("solve_time_median", "REAL"),
        ("solve_time_max", "REAL"), ("time_limit_hits", "INTEGER"),
        ("package_version", "TEXT NOT NULL"), ("definition_hash", "TEXT NOT NULL"),
        ("finished_at", "TEXT NOT NULL"),
    ),
    "solves": (
        ("experiment", "TEXT NOT NULL"), ("backend", "TEXT NOT NULL"),
        ("horizon", "INTEGER NOT NULL"), ("n_robots", "INTEGER NOT NULL"),
        ("n_targets", "INTEGER NOT NULL"), ("sample_index", "INTEGER NOT NULL"),
        ("seed", "INTEGER NOT NULL"), ("status", "TEXT NOT NULL"), ("objective", "REAL"),
        ("solve_time", "REAL NOT NULL"), ("package_version", "TEXT NOT NULL"),
        ("definition_hash", "TEXT NOT NULL"), ("finished_at", "TEXT NOT NULL"),
    ),
    # Keyed by the scenario fields that determine a bound, defined once in the bound module.
    "bounds": tuple((f, "INTEGER NOT NULL" if f in _INTEGER_FIELDS else "REAL NOT NULL")
                    for f in TRAJECTORY_FIELDS) + (
        ("method", "TEXT NOT NULL DEFAULT 'exact'"), ("a_bound", "REAL NOT NULL"), ("compute_time", "REAL"), ("milp_calls", "INTEGER"),
        ("package_version", "TEXT NOT NULL"), ("definition_hash", "TEXT NOT NULL"),
        ("finished_at", "TEXT NOT NULL"),
    ),
}
KEYS: dict[str, tuple[str, ...]] = {
    "runs": ("experiment", "controller", "n_robots", "n_targets", "work_radius",
             "overrides", "steps", "run_index"),
    "solves": ("experiment", "backend", "horizon", "n_robots", "n_targets", "sample_index"),
    "bounds": TRAJECTORY_FIELDS + ("method",),
}

#: Values of the columns schema 2 added, in the rows of stores made before them (see
#: Migrations in the module docstring).
DEFAULTS: dict[str, dict[str, Any]] = {
    "runs": {"overrides": "{}", "cpu_time": None},
    "bounds": {"method": "exact"},
}


def row_key(table: str, row: Mapping[str, Any]) -> tuple[Any, ...]:
    """The unique key of a row of ``table``: its :data:`KEYS` columns, in order.

    The one definition of a run's (or solve's) identity: the store's ``UNIQUE`` constraint,
    :meth:`ResultStore.keys`, :meth:`~cmommt.experiments.definitions.RunSpec.key` and the
    sweep's bookkeeping all use it.  ``row`` is any mapping with those names (a store row,
    the fields of a spec).
    """
    defaults = DEFAULTS.get(table, {})
    return tuple(row[c] if c in row else defaults[c] for c in KEYS[table])


_SQLITE_MAGIC = b"SQLite format 3\x00"


def _is_sqlite(path: Path) -> bool:
    """Whether the file starts as an SQLite database does (so damage is damage)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(_SQLITE_MAGIC)) == _SQLITE_MAGIC
    except OSError:
        return False


def _not_a_store(path: Path, exc: sqlite3.Error) -> UsageError:
    """The one-line error for a file that cannot be read as a store: damaged if it is an
    SQLite file that SQLite cannot read, not a store if it is no SQLite file or has no
    store tables."""
    text = " ".join(str(exc).split())
    if "locked" in text:
        return UsageError(f"db: {path} is locked by another process; try again")
    if _is_sqlite(path) and "no such table" not in text:
        return UsageError(f"db: {path} is damaged (SQLite: {text}); restore it from a copy "
                          "or use another --db")
    return UsageError(f"db: {path} is not a cmommt results store")


def connect_read_only(path: Path, timeout: float = 5.0) -> sqlite3.Connection:
    """A read-only connection that leaves no file behind.

    A store is written in WAL mode; SQLite's read-only mode still creates ``-wal`` and
    ``-shm`` beside a WAL database, and cannot remove them on close.  When no ``-wal``
    file exists, no writer has the store open, so it is opened ``immutable`` (no lock, no
    side files); with a writer at work (a sweep being watched) the ``-wal`` file is the
    writer's, and ``mode=ro`` shares it as SQLite intends.
    """
    wal = path.with_name(path.name + "-wal")
    query = "mode=ro" if wal.exists() else "mode=ro&immutable=1"
    return sqlite3.connect(f"{path.resolve().as_uri()}?{query}", uri=True, timeout=timeout)


def _read_meta(conn: sqlite3.Connection, path: Path) -> dict[str, str]:
    try:
        return dict(conn.execute("SELECT key, value FROM meta").fetchall())
    except sqlite3.DatabaseError as exc:
        raise _not_a_store(path, exc) from None


def _mismatch(path: Path, meta: Mapping[str, str], definition_json: str) -> str:
    stored = json.loads(meta.get("definition", "{}"))
    wanted = json.loads(definition_json)
    diffs = [f"{k}={stored.get(k)!r} vs {wanted.get(k)!r}"
             for k in sorted(set(stored) | set(wanted)) if stored.get(k) != wanted.get(k)]
    return (f"db: {path} was made by a different experiment definition "
            f"({'; '.join(diffs) or 'hash differs'}); use another --db/--out")


def check_store(path: str | Path, definition_json: str, definition_hash: str) -> bool:
    """Check, read-only, that an existing store belongs to this definition.

    Parameters
    ----------
    path : path-like
        The store file; it need not exist.
    definition_json, definition_hash : str
        Canonical JSON of the definition and its hash.

    Returns
    -------
    bool
        Whether the store exists already.

    Raises
    ------
    UsageError
        The file is not a store, or it was made by a different definition.  Nothing is
        written to the file in either case.
    """
    path = Path(path)
    if not path.exists():
        return False
    if not path.is_file():
        raise UsageError(f"db: {path} is not a file")
    try:
        conn = connect_read_only(path)
    except sqlite3.Error as exc:
        raise UsageError(f"db: cannot open {path}: {exc}") from None
    try:
        meta = _read_meta(conn, path)
    finally:
        conn.close()
    if meta.get("definition_hash") != definition_hash:
        raise UsageError(_mismatch(path, meta, definition_json))
    return True


def stored_count(path: str | Path, table: str = "runs") -> int:
    """Rows committed to ``table`` of the store at ``path``, read-only, from any process.

    For watching a sweep that another process is writing: 0 while the store does not exist
    yet or cannot be read (being created, locked past a 1 s wait), never an exception.
    """
    if table not in TABLES:
        raise ValueError(f"table must be one of {', '.join(TABLES)}, got {table!r}")
    path = Path(path)
    if not path.is_file():
        return 0
    try:
        conn = connect_read_only(path, timeout=1)
        try:
            return int(conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0])
        finally:
            conn.close()
    except sqlite3.Error:
        return 0


def _connect_rw(path: Path) -> sqlite3.Connection:
    # isolation_level=None: autocommit, so each INSERT is its own transaction.
    conn = sqlite3.connect(path, isolation_level=None, timeout=30.0)
    conn.execute("PRAGMA journal_mode=WAL")
    # NORMAL is durable against process death in WAL mode (only power loss can drop the
    # last commits), and avoids an fsync per run.
    conn.execute("PRAGMA synchronous=NORMAL")
    return conn


def _create_tables(conn: sqlite3.Connection) -> None:
    for table, cols in TABLES.items():
        body = ", ".join(f"{n} {t}" for n, t in cols)
        conn.execute(f"CREATE TABLE IF NOT EXISTS {table} (id INTEGER PRIMARY KEY, "
                     f"{body}, UNIQUE ({', '.join(KEYS[table])}))")


def _columns(conn: sqlite3.Connection, table: str) -> list[str]:
    """The columns ``table`` has in this file (none if it is missing)."""
    return [r[1] for r in conn.execute(f"PRAGMA table_info({table})")]


def _migrate(conn: sqlite3.Connection) -> None:
    """Bring an open store to :data:`SCHEMA_VERSION`, inside the caller's transaction.

    A table lacking a column of :data:`TABLES` is rebuilt (SQLite cannot change a
    ``UNIQUE`` constraint in place): renamed, created anew, its rows copied with their
    ids, the new columns at their defaults, the old one dropped.
    """
    for table, cols in TABLES.items():
        have = _columns(conn, table)
        if not have or all(n in have for n, _ in cols):
            continue
        old = f"{table}_schema1"
        conn.execute(f"ALTER TABLE {table} RENAME TO {old}")
        _create_tables(conn)
        kept = ", ".join(["id"] + [n for n, _ in cols if n in have])
        conn.execute(f"INSERT INTO {table} ({kept}) SELECT {kept} FROM {old}")
        conn.execute(f"DROP TABLE {old}")
    conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (SCHEMA_VERSION,))


def _literal(value: Any) -> str:
    """``value`` (None, a number or a string) as an SQL literal."""
    if value is None:
        return "NULL"
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return repr(value)


class ResultStore:
    """An open results store; see the module docstring.

    Use :meth:`open` to create or attach (after :func:`check_store`), or
    :meth:`read` to inspect any store without a definition.
    """

    def __init__(self, conn: sqlite3.Connection, path: Path, meta: dict[str, str]) -> None:
        self.conn = conn
        self.path = path
        self.meta = meta

    @classmethod
    def open(cls, path: str | Path, experiment: str, definition_json: str,
             definition_hash: str, version: str) -> ResultStore:
        """Create the store, or attach to one made by the same definition."""
        path = Path(path)
        check_store(path, definition_json, definition_hash)
        try:
            conn = _connect_rw(path)
            conn.execute("BEGIN IMMEDIATE")
            conn.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            _create_tables(conn)
            meta = _read_meta(conn, path)
            if meta and meta.get("definition_hash") == definition_hash:
                _migrate(conn)
                meta = _read_meta(conn, path)
            if not meta:
                meta = {"schema": SCHEMA_VERSION, "experiment": experiment,
                        "definition_hash": definition_hash, "definition": definition_json,
                        "created_version": version}
                conn.executemany("INSERT INTO meta VALUES (?, ?)", meta.items())
            elif meta.get("definition_hash") != definition_hash:
                # Another process created it between the check and now.
                conn.execute("ROLLBACK")
                conn.close()
                raise UsageError(_mismatch(path, meta, definition_json))
            conn.execute("COMMIT")
        except sqlite3.Error as exc:
            raise UsageError(f"db: cannot use {path}: {exc}") from None
        return cls(conn, path, meta)

    @classmethod
    def attach(cls, path: str | Path) -> ResultStore:
        """Open an existing store for adding rows that need no definition (``bounds``).

        The store's definition and runs are left as they are; missing tables (a store
        older than the ``bounds`` table) are created.
        """
        path = Path(path)
        with cls.read(path) as probe:
            meta = probe.meta
        try:
            conn = _connect_rw(path)
            conn.execute("BEGIN IMMEDIATE")
            _create_tables(conn)
            _migrate(conn)
            conn.execute("COMMIT")
            meta = _read_meta(conn, path)
        except sqlite3.Error as exc:
            raise UsageError(f"db: cannot write to {path}: {exc}") from None
        return cls(conn, path, meta)

    @classmethod
    def read(cls, path: str | Path) -> ResultStore:
        """Open an existing store read-only (for ``cmommt results``)."""
        path = Path(path)
        if not path.is_file():
            raise UsageError(f"db: no such store: {path}")
        try:
            conn = connect_read_only(path)
        except sqlite3.Error as exc:
            raise UsageError(f"db: cannot open {path}: {exc}") from None
        try:
            meta = _read_meta(conn, path)
            if "definition_hash" not in meta:
                raise UsageError(f"db: {path} is not a cmommt results store")
            # Every page once, so that damage is one line now, not a traceback mid-table.
            check = conn.execute("PRAGMA quick_check(1)").fetchone()[0]
            if check != "ok":
                raise UsageError(f"db: {path} is damaged (SQLite: {' '.join(check.split())}"
                                 "); restore it from a copy or use another --db")
        except sqlite3.DatabaseError as exc:
            conn.close()
            raise _not_a_store(path, exc) from None
        except UsageError:
            conn.close()
            raise
        return cls(conn, path, meta)

    def has_table(self, table: str) -> bool:
        """Whether ``table`` exists (stores made before a table was added lack it)."""
        return self.conn.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND "
                                 "name = ?", (table,)).fetchone() is not None

    def keys(self, table: str) -> set[tuple[Any, ...]]:
        """Unique keys of all stored rows of ``table`` (empty if the table is missing)."""
        if not self.has_table(table):
            return set()
        cols = ", ".join(self._select(table, KEYS[table]))
        return {tuple(r) for r in self.conn.execute(f"SELECT {cols} FROM {table}")}

    def _select(self, table: str, names: Iterable[str]) -> list[str]:
        """Select expressions of ``names``: the column, or (a store older than it) its
        :data:`DEFAULTS` value under its name."""
        have = set(_columns(self.conn, table))
        defaults = DEFAULTS.get(table, {})
        return [n if n in have else f"{_literal(defaults[n])} AS {n}" for n in names]

    def add(self, table: str, row: Mapping[str, Any]) -> bool:
        """Commit one row at once; ``False`` if a row with its key was stored already.

        Columns of :data:`DEFAULTS` the row lacks take their defaults (a row made as
        before schema 2 is the row it was)."""
        cols = [n for n, _ in TABLES[table]]
        row = {**DEFAULTS.get(table, {}), **row}
        missing = [c for c in cols if c not in row]
        if missing:
            raise ValueError(f"row for {table} lacks {', '.join(missing)}")
        cur = self.conn.execute(
            f"INSERT OR IGNORE INTO {table} ({', '.join(cols)}) "
            f"VALUES ({', '.join('?' * len(cols))})", [row[c] for c in cols])
        return cur.rowcount == 1

    def rows(self, table: str, where: str = "", params: Iterable[Any] = ()) -> list[dict[str, Any]]:
        """All rows of ``table`` as dicts, in insertion order (none if the table is missing)."""
        if not self.has_table(table):
            return []
        cols = ", ".join(["id"] + self._select(table, [n for n, _ in TABLES[table]]))
        cur = self.conn.execute(f"SELECT {cols} FROM {table} {where} ORDER BY id",
                                tuple(params))
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def count(self, table: str) -> int:
        if not self.has_table(table):
            return 0
        return int(self.conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0])

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
