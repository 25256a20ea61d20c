"""The sweep's results table in SQLite: one row per point, committed per chunk.

Table `results`: `idx` (the point index, primary key), `hash` (the design's
content hash, indexed; empty for a point that is not a valid design), one
column per varied spec key (its value; lists as JSON), `error` (why the
point is not a valid design or could not be screened; NULL otherwise),
`tool_version` and `code_hash` (the mehpp-cad version and the sha256 of the
package sources that screened the row, `mehpp_cad.provenance`), then one
column per scalar of the screen's `to_dict()` flattened with dots
('right.p_close_kpa'; lists as JSON text; booleans 0/1). Columns are added as
they first appear. Table `meta`: spec_hash, spec_name, n_points, keys, hifi, tool_version,
code_hash (`--resume` refuses a database screened by other code).

WAL journal, one transaction per chunk: a killed sweep leaves whole chunks;
`--resume` computes only the missing indices. The CSV export holds the same
table ordered by idx, floats written with repr (round-trip exact).
"""

from __future__ import annotations

import csv
import io
import json
import re
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from ..errors import BadInput

__all__ = ["Store", "RowGroups", "CsvStream", "remove_stale_csv_temps", "DB_NAME", "CSV_NAME", "FIXED_COLUMNS"]

DB_NAME = "results.sqlite"
CSV_NAME = "results.csv"
#: `mehpp sweep --best K --check-fe`'s comparison of the best designs on the FE (the report reads it)
FE_CHECK_NAME = "fe_check.json"
FIXED_COLUMNS = ("idx", "hash", "error")


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


#: cell types SQLite takes as they are (an exact type test per cell: cheaper than isinstance)
_PLAIN = frozenset({float, int, str, type(None)})


def _cell(v: Any) -> Any:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v)
    return v


@dataclass(frozen=True)
class RowGroups:
    """A chunk's rows as the table takes them: groups of rows with the same columns in the
    same order (every screened row of a chunk, every error row), each group its column names
    once and one tuple of cells per row (booleans 0/1, lists as JSON text: `_cell`).

    What a worker sends back for a chunk: the names are pickled once per group instead of
    once per row, the cells are converted in the worker (in parallel) instead of the parent,
    and each group goes into SQLite in one `executemany`. csv / csv_names: the rows' lines of
    results.csv (one per row, in index order, under the columns csv_names), formatted by the worker for
    `CsvStream`; None where the chunk's groups do not share one column order.
    """

    groups: tuple[tuple[tuple[str, ...], tuple[tuple[Any, ...], ...]], ...]
    csv: tuple[str, ...] | None = None
    csv_names: tuple[str, ...] | None = None
    span: tuple[int, int] | None = None   # (first idx, last idx + 1) of a contiguous chunk

    @classmethod
    def from_dicts(cls, rows: Iterable[dict[str, Any]], csv_text: bool = False) -> "RowGroups":
        """Group rows (dicts with idx first); csv_text: also their CSV lines (see `CsvStream`)."""
        return cls.from_rows(((tuple(row), tuple([v if type(v) in _PLAIN else _cell(v) for v in row.values()]))
                              for row in rows), csv_text)

    @classmethod
    def from_rows(cls, rows: Iterable[tuple[tuple[str, ...], tuple[Any, ...]]], csv_text: bool = False
                  ) -> "RowGroups":
        """Group rows given as (column names, cells as the table takes them: `_cell`), idx first,
        in index order; csv_text: also their CSV lines (see `CsvStream`)."""
        groups: dict[tuple[str, ...], list[tuple[Any, ...]]] = {}
        ordered = []
        for names, cells in rows:
            groups.setdefault(names, []).append(cells)
            ordered.append(cells)
        text = names = span = None
        if csv_text and ordered:
            widest = max(groups, key=len)
            first = ordered[0][0]
            contiguous = all(c[0] == first + k for k, c in enumerate(ordered))
            if contiguous and all(widest[:len(n)] == n for n in groups):
                names, span = widest, (first, first + len(ordered))
                text = _csv_lines(ordered, len(widest))
        return cls(tuple((n, tuple(c)) for n, c in groups.items()), text, names, span)

    def __len__(self) -> int:
        return sum(len(cells) for _, cells in self.groups)

    def dicts(self) -> list[dict[str, Any]]:
        """The rows as dicts (cells as stored), ordered by idx."""
        out = [dict(zip(names, c)) for names, cells in self.groups for c in cells]
        return sorted(out, key=lambda r: r["idx"])


def _csv_lines(rows: list[tuple[Any, ...]], width: int) -> tuple[str, ...]:
    """CSV lines of rows as `Store.write_csv` writes them from the table (tested byte for byte):
    shorter rows padded with empty cells (the columns they lack are NULL there), NaN empty
    (SQLite stores NaN as NULL), a float as its repr, a string quoted as the csv module quotes it.

    Rows of one width (a chunk of screened rows) are formatted column by column (`_csv_column`:
    one type test per column, each distinct string's text once), the others cell by cell
    (`_csv_cells`); the lines are joined row by row.
    """
    if not rows:
        return ()
    if any(len(c) != width for c in rows):
        return _csv_cells(rows, width)
    texts = [_csv_column(col) for col in zip(*rows)]
    texts[-1] = [t + "\n" for t in texts[-1]]
    return tuple(map(",".join, zip(*texts)))


def _csv_column(col: tuple[Any, ...]) -> list[str]:
    """One column's cells as `_csv_cells` writes them."""
    kinds = set(map(type, col))
    if kinds == {float}:
        uniq = set(col)
        if 2 * len(uniq) > len(col):
            out = list(map(repr, col))
        else:   # most of a grid chunk's float columns repeat a few values: each repr once
            memo = {v: repr(v) for v in uniq}
            out = [memo[v] for v in col]
            if 0.0 in memo:   # 0.0 and -0.0 are one key but two texts
                out = [repr(v) if v == 0.0 else t for v, t in zip(col, out)]
        if "nan" in out:
            out = ["" if t == "nan" else t for t in out]
        return out
    if kinds == {int}:
        return list(map(str, col))
    if kinds == {str}:
        memo = {v: _csv_field(v) for v in set(col)}
        return [memo[v] for v in col]
    if kinds == {type(None)}:
        return [""] * len(col)
    return [line[:-1] for line in _csv_cells([(v,) for v in col], 1)]


def _csv_cells(rows: list[tuple[Any, ...]], width: int) -> tuple[str, ...]:
    """`_csv_lines` cell by cell, each distinct cell's text made once per chunk."""
    floats: dict[float, str] = {}
    texts: dict[str, str] = {}
    out = []
    for cells in rows:
        parts = []
        for v in cells:
            t = type(v)
            if t is float:
                f = floats.get(v)
                if f is None:
                    f = "" if v != v else repr(v)
                    if v != 0.0:   # 0.0 and -0.0 are one dict key but two texts
                        floats[v] = f
            elif t is str:
                f = texts.get(v)
                if f is None:
                    f = texts[v] = _csv_field(v)
            elif v is None:
                f = ""
            elif t is int:
                f = str(v)
            else:
                f = _csv_field(v)
            parts.append(f)
        if len(cells) < width:
            parts.extend([""] * (width - len(cells)))
        out.append(",".join(parts) + "\n")
    return tuple(out)


#: what makes the csv module quote a field (its lineterminator here is "\n"; a "\r" goes to the module)
_QUOTED = re.compile(r'[,"\n]').search


def _csv_field(v: Any) -> str:
    """One cell as the csv module writes it inside a row of several cells (a row of one
    empty cell is written '""', hence the second cell)."""
    if type(v) is str and v and "\r" not in v:
        return '"' + v.replace('"', '""') + '"' if _QUOTED(v) else v
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([v, None])
    return buf.getvalue()[:-2]


class CsvStream:
    """results.csv written while a fresh sweep runs, from the CSV lines its workers formatted
    (`RowGroups.csv`), in index order, into a temporary file renamed into place by `finish`.

    The export from the finished table (`Store.export_csv`) formats every row in the parent
    after the workers are done, one core busy and the other idle (0.27 ms a row, about a third
    of a 20,000-design linear sweep's wall time); this formats them in the workers, in parallel
    with the screening. The first chunk's columns are the header; a chunk whose columns are a
    prefix of them (only invalid points: no screen outputs) has its lines padded with empty
    cells, as the table has NULL there. `finish` keeps the file only if it is exactly what the
    export would write: every chunk came with its lines, the header is the table's final column
    order; otherwise (and on `abandon`) the file is dropped and the caller exports the table.
    """

    #: chunks held while an earlier one is still running; beyond this, give up (memory stays flat)
    MAX_HELD = 64

    def __init__(self, out_dir: str | Path):
        from contextlib import ExitStack

        from ..atomic import atomic_open

        self.target = Path(out_dir) / CSV_NAME
        self._stack: Any = ExitStack()
        self._fh = self._stack.enter_context(atomic_open(self.target, "w", encoding="utf-8", newline=""))
        self._names: tuple[str, ...] | None = None
        self._next = 0
        self._held: dict[int, RowGroups] = {}

    @property
    def open(self) -> bool:
        return self._stack is not None

    def add(self, rows: RowGroups) -> None:
        """One chunk's rows (any order of chunks)."""
        if self._stack is None:
            return
        if rows.csv is None or rows.span is None or rows.csv_names is None:
            self.abandon()
            return
        self._held[rows.span[0]] = rows
        while self._next in self._held:
            r = self._held.pop(self._next)
            names, lines = r.csv_names, r.csv
            if self._names is None:
                self._names = names
                csv.writer(self._fh, lineterminator="\n").writerow(names)
            if names != self._names:
                if self._names[:len(names)] != names:   # type: ignore[index]
                    self.abandon()
                    return
                pad = "," * (len(self._names) - len(names))
                lines = tuple(line[:-1] + pad + "\n" for line in lines)   # type: ignore[union-attr]
            self._fh.write("".join(lines))   # type: ignore[arg-type]
            self._next = r.span[1]   # type: ignore[index]
        if len(self._held) > self.MAX_HELD:
            self.abandon()

    def finish(self, columns: list[str], n_points: int) -> Path | None:
        """Put the file in place if it holds all n_points rows under the table's columns;
        else drop it (None: export the table instead)."""
        if self._stack is None:
            return None
        if self._held or self._next != n_points or self._names is None or list(self._names) != list(columns):
            self.abandon()
            return None
        stack, self._stack = self._stack, None
        stack.close()   # flush, fsync, rename
        return self.target

    def abandon(self) -> None:
        """Drop the temporary file (nothing is left behind)."""
        if self._stack is None:
            return
        stack, self._stack = self._stack, None
        self._held.clear()
        try:
            raise _Abandoned
        except _Abandoned:
            import sys

            stack.__exit__(*sys.exc_info())   # atomic_open removes its temporary file


class _Abandoned(Exception):
    pass


def remove_stale_csv_temps(out_dir: str | Path) -> None:
    """Temporary CSV files a killed sweep left in out_dir (atomic_open's names)."""
    for p in Path(out_dir).glob(f".{CSV_NAME}.*.tmp"):
        p.unlink(missing_ok=True)


class Store:
    """Open (or create) the results database of one sweep folder."""

    def __init__(self, out_dir: str | Path):
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / DB_NAME
        self.con: sqlite3.Connection | None = None
        self._columns: list[str] = []

    # -- opening
    @staticmethod
    def existing_rows(out_dir: str | Path) -> int:
        """Rows in an existing database of out_dir (0 if none); does not create anything."""
        path = Path(out_dir) / DB_NAME
        if not path.is_file():
            return 0
        con = sqlite3.connect(path)
        try:
            return int(con.execute("SELECT COUNT(*) FROM results").fetchone()[0])
        except sqlite3.DatabaseError:
            return 0
        finally:
            con.close()

    @staticmethod
    def stored_meta(out_dir: str | Path) -> dict[str, str]:
        path = Path(out_dir) / DB_NAME
        if not path.is_file():
            return {}
        con = sqlite3.connect(path)
        try:
            return dict(con.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError:
            return {}
        finally:
            con.close()

    def open(self, spec_hash: str, spec_name: str, n_points: int, keys: list[str]) -> "Store":
        """Create the tables if new; the caller has checked resume rules (see `check_resume`)."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        con = sqlite3.connect(self.path, isolation_level=None, timeout=30)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        con.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        cols = ", ".join([_q("idx") + " INTEGER PRIMARY KEY", _q("hash") + " TEXT"]
                         + [_q(k) for k in keys] + [_q("error") + " TEXT"])
        con.execute(f"CREATE TABLE IF NOT EXISTS results ({cols})")
        con.execute("CREATE INDEX IF NOT EXISTS results_hash ON results (hash)")
        con.execute("BEGIN")
        for k, v in (("spec_hash", spec_hash), ("spec_name", spec_name),
                     ("n_points", str(n_points)), ("keys", json.dumps(keys))):
            con.execute("INSERT OR IGNORE INTO meta VALUES (?, ?)", (k, v))
        con.execute("COMMIT")
        self.con = con
        self._columns = [r[1] for r in con.execute("PRAGMA table_info(results)")]
        return self

    def close(self) -> None:
        if self.con is not None:
            self.con.close()
            self.con = None

    # -- writing
    def done(self) -> set[int]:
        assert self.con is not None
        return {r[0] for r in self.con.execute("SELECT idx FROM results")}

    def done_in(self, start: int, stop: int) -> set[int]:
        """The stored indices in [start, stop) (one chunk: memory stays flat)."""
        assert self.con is not None
        return {r[0] for r in self.con.execute(
            "SELECT idx FROM results WHERE idx >= ? AND idx < ?", (start, stop))}

    def write_chunk(self, rows: Iterable[dict[str, Any]] | RowGroups) -> int:
        """Insert rows (dicts with idx, hash, error, keys and outputs, or `RowGroups`) in one
        transaction.

        Rows with the same columns in the same order (every screened row of a
        chunk, every error row) go in one `executemany`: the main process
        writes while the workers screen, so its cost per row bounds a sweep's
        throughput (one execute per row was ~1 ms a row at 90 columns).
        """
        assert self.con is not None
        table = rows if isinstance(rows, RowGroups) else RowGroups.from_dicts(rows)
        n = len(table)
        if not n:
            return 0
        con = self.con
        try:
            con.execute("BEGIN IMMEDIATE")
            for names, _ in table.groups:
                for k in names:
                    if k not in self._columns:
                        con.execute(f"ALTER TABLE results ADD COLUMN {_q(k)}")
                        self._columns.append(k)
            for names, values in table.groups:
                con.executemany(f"INSERT OR IGNORE INTO results ({', '.join(map(_q, names))}) "
                                f"VALUES ({', '.join('?' * len(names))})", values)
            con.execute("COMMIT")
        except BaseException:
            # an interrupt (Ctrl-C, SIGTERM) may land after COMMIT has ended the transaction, or
            # before BEGIN opened it: a ROLLBACK then raises "no transaction is active", which
            # would replace the interrupt (exit 130) by an internal error (exit 1)
            if con.in_transaction:
                con.execute("ROLLBACK")
            raise
        return n

    # -- reading
    @property
    def columns(self) -> list[str]:
        return list(self._columns)

    def rows(self) -> Iterator[dict[str, Any]]:
        """Every row as a dict, ordered by idx."""
        assert self.con is not None
        cur = self.con.execute("SELECT * FROM results ORDER BY idx")
        names = [d[0] for d in cur.description]
        for r in cur:
            yield dict(zip(names, r))

    def count(self) -> int:
        assert self.con is not None
        return int(self.con.execute("SELECT COUNT(*) FROM results").fetchone()[0])

    def write_csv(self, fh) -> None:
        """The table as CSV (header = column names) into a text file, ordered by idx, streamed."""
        assert self.con is not None
        cur = self.con.execute("SELECT * FROM results ORDER BY idx")
        names = [d[0] for d in cur.description]
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names)
        # the csv module writes None as "" and a float as str(v), which is repr(v) (round-trip
        # exact) -- in C, without a Python expression per cell
        w.writerows(cur)

    def csv_text(self) -> str:
        buf = io.StringIO()
        self.write_csv(buf)
        return buf.getvalue()

    def export_csv(self) -> Path:
        """Write results.csv next to the database, atomically.

        Streamed row by row through atomic.atomic_open, without holding the
        whole table in memory (it grows with the number of designs).
        """
        from ..atomic import atomic_open

        target = self.out_dir / CSV_NAME
        with atomic_open(target, "w", encoding="utf-8", newline="") as fh:
            self.write_csv(fh)
        return target


def open_readonly(out_dir: str | Path) -> Store:
    """Open an existing sweep folder's database for reading (BadInput if absent)."""
    store = Store(out_dir)
    if not store.path.is_file():
        raise BadInput("DIR", str(out_dir), f"holds no sweep database ({DB_NAME})")
    con = sqlite3.connect(f"file:{store.path}?mode=ro", uri=True)
    store.con = con
    store._columns = [r[1] for r in con.execute("PRAGMA table_info(results)")]
    if not store._columns:
        raise BadInput("DIR", str(out_dir), "the sweep database has no results table")
    return store
