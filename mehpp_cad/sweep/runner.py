"""Run a sweep's points: chunks of indices -> rows, on local processes or a Dask cluster.

Chunks are fixed index ranges [k * chunk, (k + 1) * chunk) of the spec, the
same whatever the number of workers or the scheduler, and each chunk is
computed by a pure function of its indices (`run_chunk`): the force-curve
caches are keyed by exact geometry and the engine's rounded cache is emptied
before each new computation, so local, Dask and resumed runs give identical
rows. Rows are handed to `on_rows` as chunks finish (any order); the table is
ordered by index when read.
"""

from __future__ import annotations

import functools
import gc
import os
import signal
import threading
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np

from ..errors import BadInput
from .spec import SweepSpec
from .store import RowGroups

__all__ = ["run_chunk", "chunks_to_run", "iter_chunks", "run_local", "run_dask", "connect_dask",
           "ChunkPool", "default_workers", "preload"]

_LOCK = threading.Lock()  # threads of one process (Dask processes=False) share the caches
_WORKER_SPEC: SweepSpec | None = None


def iter_chunks(spec: SweepSpec, done_in: Callable[[int, int], set[int]] | None = None
                ) -> Iterator[list[int]]:
    """The missing indices of each fixed chunk, one chunk at a time (memory stays flat).

    done_in(start, stop): the finished indices in [start, stop) (a database
    query), or None for a fresh sweep. Whole chunks: a chunk commits at once.
    """
    for start in range(0, spec.n_points, spec.chunk):
        stop = min(start + spec.chunk, spec.n_points)
        done = done_in(start, stop) if done_in is not None else ()
        idx = [i for i in range(start, stop) if i not in done]
        if idx:
            yield idx


def chunks_to_run(spec: SweepSpec, done: set[int]) -> list[list[int]]:
    """All missing chunks as a list (small sweeps and tests; see `iter_chunks`)."""
    return list(iter_chunks(spec, lambda a, b: done))


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, BadInput):
        return str(exc)
    return f"internal error: {type(exc).__name__}: {exc}"


def _screen_isolating(screen_table, designs: list, hifi: bool) -> list[Any]:
    """screen_table on the batch; where it raises, on each half in turn, down to the
    failing designs, whose rows get the error text (k bad designs in a chunk of n
    cost about 2 k log2 n batches, not n screens one by one)."""
    if not designs:
        return []
    try:
        return list(screen_table(designs, hifi=hifi))
    except Exception as exc:  # noqa: BLE001 - recorded in the row, not fatal
        if len(designs) == 1:
            return [_error_text(exc)]
    mid = len(designs) // 2
    return _screen_isolating(screen_table, designs[:mid], hifi) + _screen_isolating(screen_table, designs[mid:], hifi)


def run_chunk(spec: SweepSpec, indices: Sequence[int], hifi: bool = False, csv_text: bool = False) -> RowGroups:
    """Rows of the given point indices as the table takes them (see store.py for the columns);
    csv_text: with their results.csv lines too (`store.CsvStream`).

    A screened row's cells are the point's (idx, hash, varied values, error, tool_version,
    code_hash) followed by the screen's columns (`batch.screen_table`); a point that is not a
    valid design or could not be screened has the first part only, with its error."""
    from ..provenance import code_hash, tool_version
    from .batch import screen_table
    from .store import _cell

    version, code = tool_version(), code_hash()
    keys = tuple(spec.keys)
    head = ("idx", "hash", *keys, "error", "tool_version", "code_hash")

    with _LOCK:
        rows: list[list[Any]] = []
        designs, slots = [], []
        for i in indices:
            vals = spec.values(i)
            cells = [int(i), None, *(v if type(v) in _PLAIN_CELL else _cell(v) for v in (vals[k] for k in keys)),
                     None, version, code]
            try:
                d = spec.point_design(i, vals)
            except BadInput as exc:
                cells[len(keys) + 2] = str(exc)
            else:
                cells[1] = d.content_hash
                designs.append(d)
                slots.append(len(rows))
            rows.append(cells)
        out: list[tuple[tuple[str, ...], tuple[Any, ...]]] = [(head, tuple(c)) for c in rows]
        merged: dict[tuple[str, ...], tuple] = {}
        table = screen_table if spec.flow is None else functools.partial(screen_table, flow=spec.flow)
        for slot, res in zip(slots, _screen_isolating(table, designs, hifi)):
            if isinstance(res, Exception):
                res = _error_text(res)
            if isinstance(res, str):
                rows[slot][len(keys) + 2] = res
                out[slot] = (head, tuple(rows[slot]))
                continue
            names, cells = res
            m = merged.get(names)
            if m is None:
                m = merged[names] = _merge(head, names)
            all_names, over, keep = m
            base = rows[slot]
            for at, j in over:   # a varied key the screen reports too (section.model): the screen's value
                base[at] = cells[j]
            out[slot] = (all_names, tuple(base) + (cells if keep is None else tuple([cells[j] for j in keep])))
        return RowGroups.from_rows(out, csv_text)


def _merge(head: tuple[str, ...], names: tuple[str, ...]) -> tuple:
    """(the row's column names, [(head position, names position)] of the screen's columns that
    are head columns, the positions of the others or None if all): as a dict row of the head
    updated by the screen's flat dict has them (a varied key keeps its place, the screen's value)."""
    pos = {k: j for j, k in enumerate(head)}
    over = [(pos[n], j) for j, n in enumerate(names) if n in pos]
    keep = [j for j, n in enumerate(names) if n not in pos]
    return head + tuple(names[j] for j in keep), over, (keep if over else None)


#: cell types the table takes as they are
_PLAIN_CELL = frozenset({float, int, str, type(None)})


# --------------------------------------------------------------------------- local pool

def _die_with_parent() -> None:
    """Linux: a worker gets SIGKILL when the sweep process dies (kill -9 leaves no orphans)."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _init_pool_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    _die_with_parent()


def _init_worker(spec: SweepSpec) -> None:
    global _WORKER_SPEC
    _init_pool_worker()
    _WORKER_SPEC = spec


class ChunkPool:
    """The sweeps' local workers for other batch jobs (yield samples, an optimiser's generation):
    map a picklable function over chunks, results in order.

    Forked (where the platform can) when entered, so the workers share what the caller has
    already loaded (the screen's modules, the compiled frame kernel: warm up first); Ctrl-C is
    left to the parent, a worker dies with it, and leaving the block by an exception kills
    the workers (a chunk in flight is dropped). workers <= 1: everything in this process.
    """

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self._pool = None

    def __enter__(self) -> "ChunkPool":
        if self.workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                             initializer=_init_pool_worker)
        return self

    def map(self, fn: Callable[[Any], Any], chunks: Sequence[Any]) -> list[Any]:
        if self._pool is None or len(chunks) <= 1:
            return [fn(c) for c in chunks]
        return list(self._pool.map(fn, chunks))

    def split(self, n: int) -> list[np.ndarray]:
        """Index arrays of n items in at most `workers` contiguous chunks (none empty)."""
        return [i for i in np.array_split(np.arange(n), min(self.workers, max(n, 1))) if len(i)]

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._pool is None:
            return
        if exc_type is None:
            self._pool.shutdown(wait=True)
            return
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.kill()
            proc.join()


def _worker_chunk(indices: list[int], hifi: bool, csv_text: bool) -> RowGroups:
    assert _WORKER_SPEC is not None
    return run_chunk(_WORKER_SPEC, indices, hifi, csv_text)


def preload(spec: SweepSpec, hifi: bool = False) -> None:
    """Import the screen's modules and load the compiled frame kernel in this process by
    screening the spec's first point (its row is not kept), so that forked workers inherit
    them instead of each paying for them (about 1-2 s of CPU per worker: imports, numba's
    cache load; measured on throughput.toml). A point that fails is fine: the loading is done.
    """
    try:
        run_chunk(spec, [0], hifi)
    except Exception:  # noqa: BLE001 - only a warm-up; the sweep reports real errors
        pass


def run_local(spec: SweepSpec, chunks: Iterable[list[int]], workers: int, hifi: bool,
              on_rows: Callable[[RowGroups], None], csv_text: bool = False) -> None:
    """Run chunks on `workers` local processes (1: in this process); csv_text: rows with
    their CSV lines (`run_chunk`)."""
    if workers <= 1 or spec.n_points <= spec.chunk:
        for c in chunks:
            on_rows(run_chunk(spec, c, hifi, csv_text))
        return
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    if ctx is not None:
        preload(spec, hifi)   # before forking: the workers share what it loaded
        # what the parent holds now (modules, the loaded kernels, the spec) lives as long as the
        # sweep: moved out of the collector's generations, the workers' (and the parent's)
        # collections no longer traverse it, and its pages stay shared after the fork (with the
        # collector off altogether a linear chunk ran ~15 % faster in-process)
        gc.freeze()
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                               initargs=(spec,))
    pending: set = set()
    todo = iter(chunks)
    try:
        for c in _take(todo, 2 * workers):
            pending.add(pool.submit(_worker_chunk, c, hifi, csv_text))
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                on_rows(f.result())
                for c in _take(todo, 1):
                    pending.add(pool.submit(_worker_chunk, c, hifi, csv_text))
    except BaseException:
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:   # a chunk in flight is dropped: it was not committed
            p.kill()
            p.join()
        raise
    finally:
        if ctx is not None:
            gc.unfreeze()
    pool.shutdown(wait=True)


def _take(it: Iterable, n: int) -> list:
    out = []
    for x in it:
        out.append(x)
        if len(out) >= n:
            break
    return out


# --------------------------------------------------------------------------- dask

def connect_dask(address: str):
    """A Dask distributed Client for `address`; BadInput when dask is missing or unreachable."""
    try:
        from distributed import Client
    except ImportError:
        raise BadInput("--scheduler", address, "needs dask distributed: pip install "
                       "'mehpp-cad[dask]'") from None
    try:
        return Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise BadInput("--scheduler", address, f"cannot connect ({exc})") from None


def run_dask(spec: SweepSpec, chunks: Iterable[list[int]], client: Any, hifi: bool,
             on_rows: Callable[[RowGroups], None], csv_text: bool = False) -> None:
    """Run chunks on a Dask distributed client (see `connect_dask`); the caller closes it."""
    from distributed import as_completed

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    spec_f = client.scatter(spec, broadcast=True)
    todo = iter(chunks)
    tag = spec.spec_hash[:12]

    def submit(c: list[int]):
        return client.submit(run_chunk, spec_f, c, hifi, csv_text, key=f"mehpp-sweep-{tag}-{c[0]}", pure=False)

    first = [submit(c) for c in _take(todo, 4 * n_workers)]
    if not first:
        return
    ac = as_completed(first, loop=client.loop)
    for fut in ac:
        on_rows(fut.result())
        fut.release()
        for c in _take(todo, 1):
            ac.add(submit(c))


def default_workers() -> int:
    """Local cores (the process's CPU affinity where known)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover
        return max(1, os.cpu_count() or 1)
