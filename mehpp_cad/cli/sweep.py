"""`mehpp sweep SPEC`: screen every point of a design-space sweep into SQLite, CSV and a report."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from ..sweep.spec import LARGE_SWEEP
from ..sweep.store import FE_CHECK_NAME
from ._common import add_workers_option, workers_from


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "sweep",
        help="screen a grid / quasi-random sample of designs (no CAD) into a database and a report",
        description="Expand a sweep spec (designs/sweeps/README.md) into design points, screen "
        "each one (forces -> fit -> a vs a_crit -> loop; no CAD) on local cores or a Dask "
        "cluster, commit the rows to OUT/results.sqlite chunk by chunk, export "
        "OUT/results.csv and write OUT/report.html and OUT/report.md. Points that are not "
        "valid designs are recorded with their error. With a [flow] table, the points that pump "
        "get mehpp simulate's flow columns too. An interrupted sweep continues with "
        "--resume.",
    )
    p.add_argument("spec", help="path to a sweep spec .toml file")
    p.add_argument("--out", metavar="DIR", help="output folder (default exports/sweeps/<spec name>/)")
    add_workers_option(p)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786 "
                   "(pip install 'mehpp-cad[dask]')")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in OUT: finished points are kept, the rest computed")
    p.add_argument("--best", type=int, metavar="K",
                   help="list the K best designs (those that pump by the section verdict first, then by margin, then by "
                   "lower controller pressure; by the spec's [flow] rank_by column when it names one)")
    p.add_argument("--build", action="store_true",
                   help="with --best: build their printable parts into OUT/best/<hash12>/")
    p.add_argument("--check-fe", action="store_true",
                   help="with --best: screen the K best again on the FE section model (about a minute each "
                   "the first time, stored after) and report both verdicts, the switching pressures and the "
                   f"fast model's error on each into OUT/{FE_CHECK_NAME} and the report")
    p.add_argument("--hifi", action="store_true",
                   help="screen every point with the hi-fi loop too (slow: no batch path)")
    p.add_argument("--no-report", action="store_true", help="skip report.html / report.md")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--yes", action="store_true",
                   help=f"start a sweep of more than {LARGE_SWEEP:,} points (without it, or the "
                   "spec's [run] yes = true, a large sweep only prints its point count, "
                   "estimated time and disk, and exits 2)")
    return p


def best_rows(store, k: int, rank_by: str | None = None) -> list[dict]:
    """The k best rows, ranked as the report ranks them (report.sweep_report.rank_best; rank_by:
    the spec's [flow] rank_by column)."""
    from ..report.sweep_report import rank_best

    return rank_best(store.rows(), k, rank_by)


def run(args: argparse.Namespace) -> int:
    from ..errors import BadInput
    from ..sweep.runner import connect_dask
    from ..sweep.spec import load_spec
    from ..sweep.store import Store

    spec = load_spec(args.spec)
    workers = workers_from(args)
    if args.best is not None and args.best < 1:
        raise BadInput("--best", args.best, "must be at least 1")
    if args.build and args.best is None:
        raise BadInput("--build", True, "needs --best K (which designs to build)")
    if args.check_fe and args.best is None:
        raise BadInput("--check-fe", True, "needs --best K (which designs to check)")
    if args.scheduler and args.workers is not None:
        raise BadInput("--workers", args.workers, "applies to local runs; the Dask cluster sets "
                       "its own workers (drop --workers or --scheduler)")
    from ..paths import check_sweep_folder, folder_under, preflight_folder
    from ..sweep.spec import sweep_cost

    out = Path(args.out) if args.out else folder_under(Path("exports") / "sweeps", spec.name, "name")
    section = spec.base_raw.get("section")
    base_model = str(section.get("model", "auto")) if isinstance(section, dict) else "auto"
    if args.check_fe and base_model == "fe":
        raise BadInput("--check-fe", True, "the sweep already screens on the FE (section.model = \"fe\"): "
                       "there is nothing to check it against")
    cost = sweep_cost(spec.n_points, 1 if args.scheduler else workers, base_model,
                      None if spec.flow is None else spec.flow.tier)
    if spec.n_points > LARGE_SWEEP and not (args.yes or spec.raw.get("run", {}).get("yes")):
        raise BadInput("--yes", False, f"this is a large sweep: {cost.describe(workers)}; pass "
                       "--yes (or set [run] yes = true in the spec) to start it")
    preflight_folder(out, "--out", cost.bytes)
    check_sweep_folder(out, "--out")
    existing = Store.existing_rows(out)
    meta = Store.stored_meta(out)
    if existing and not args.resume:
        raise BadInput("--out", str(out), f"already holds a sweep database with {existing} rows; "
                       "pass --resume to continue it or choose another --out")
    if args.resume and meta:
        if meta.get("spec_hash") != spec.spec_hash:
            raise BadInput("--resume", args.spec, f"the database in {out} was made by a different "
                           f"spec (or base design, or chunk); its spec hash is "
                           f"{meta.get('spec_hash', '?')[:12]}, this one {spec.spec_hash[:12]}")
        from ..provenance import code_hash, tool_version

        if meta.get("code_hash", code_hash()) != code_hash():
            raise BadInput("--resume", str(out), f"the database in {out} was screened by other code "
                           f"(mehpp-cad {meta.get('tool_version', '?')}, code hash "
                           f"{meta.get('code_hash', '?')[:12]}; this is {tool_version()}, "
                           f"{code_hash()[:12]}): its rows and new ones would not be comparable; "
                           "sweep into another --out")
        if meta.get("hifi", "0") != str(int(args.hifi)):
            raise BadInput("--hifi", args.hifi, f"the database in {out} was computed "
                           f"{'with' if meta.get('hifi') == '1' else 'without'} --hifi")

    client = connect_dask(args.scheduler) if args.scheduler else None   # before writing anything
    try:
        return _sweep(args, spec, out, workers, client)
    finally:
        if client is not None:
            client.close()


def _sweep(args, spec, out: Path, workers: int, client) -> int:
    from ..sweep.runner import iter_chunks, run_dask, run_local
    from ..sweep.store import CsvStream, Store, remove_stale_csv_temps

    store = Store(out).open(spec.spec_hash, spec.name, spec.n_points, spec.keys)
    _store_meta(store, spec, args.hifi)
    n_done = store.count()
    remove_stale_csv_temps(out)   # a killed sweep's
    # a fresh sweep writes results.csv as its chunks come in, from lines the workers format;
    # a resumed one exports the table at the end
    stream = CsvStream(out) if n_done == 0 else None
    # streamed: one chunk's indices at a time, whatever the sweep's size
    chunks = iter_chunks(spec, store.done_in if n_done else None)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        tqdm.monitor_interval = 0  # no monitor thread: worker processes are forked
        bar = tqdm(total=spec.n_points, initial=n_done, unit="design", file=sys.stderr,
                   desc=f"sweep {spec.name}", dynamic_ncols=True, smoothing=0.1)

    def on_rows(rows) -> None:
        store.write_chunk(rows)
        if stream is not None:
            stream.add(rows)
        if bar is not None:
            bar.update(len(rows))

    previous = _sigterm_as_interrupt()
    try:
        if args.scheduler:
            run_dask(spec, chunks, client, args.hifi, on_rows, csv_text=stream is not None)
        else:
            run_local(spec, chunks, workers, args.hifi, on_rows, csv_text=stream is not None)
    except KeyboardInterrupt:
        if stream is not None:
            stream.abandon()
        if bar is not None:
            bar.close()
        store.export_csv()
        # the last line, "mehpp sweep: interrupted", is main()'s, as for every command
        sys.stderr.write(f"mehpp sweep: {store.count()} of {spec.n_points} points are in "
                         f"{store.path}; continue with --resume\n")
        store.close()
        raise
    except BaseException:
        if stream is not None:
            stream.abandon()   # its temporary file
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if bar is not None:
        bar.close()
    csv_path = (stream.finish(store.columns, spec.n_points) if stream is not None else None) \
        or store.export_csv()
    summary = _summary(store)
    print(f"sweep {spec.name}: {spec.n_points} points, {summary['valid']} valid designs, "
          f"{summary['peristaltic']} pump (section verdict), {summary['passes']} pass the paper's "
          f"a_mi < a_crit, "
          f"{summary['errors']} errors")
    if summary["top_error"] is not None:
        print(f"  commonest error ({summary['top_error_count']} of {summary['errors']}): {summary['top_error']}")
    if spec.flow is not None:
        eta = spec.flow.wall_loss_factor
        print(f"  flow ({spec.flow.tier} tier, {spec.flow.frequency_hz:g} Hz, wall loss factor "
              + ("each design's own" if eta is None else f"{eta:g}") + f"): computed for {summary['flow']} "
              f"designs that pump, refused for {summary['flow_refused']} (flow.error)")
        if spec.flow.tier != "cells":
            from ..flow.tier_errors import describe_tier_error

            print(f"  {describe_tier_error(spec.flow.tier)}")
    print(f"wrote {store.path}")
    print(f"wrote {csv_path}")
    rank_col = None if spec.flow is None else spec.flow.rank_column
    best = best_rows(store, args.best, rank_col) if args.best else []
    for rank, r in enumerate(best, 1):
        flow = "" if spec.flow is None or r.get("flow.net_volume_ul") is None else (
            f", {r['flow.net_volume_ul']:.4g} uL/cycle, {r['flow.mean_flow_ml_min']:.4g} mL/min")
        narrow = " (a narrow wall: the frame's bar there is wide)" if _narrow(r) else ""
        verdict = (f"pumps {str(r.get('sequence.direction')).replace('_', ' ')}"
                   if r.get("sequence.peristaltic") == 1 else "does not pump")
        print(f"  best {rank}: point {r['idx']} ({r['hash'][:12]}) {verdict}, right section "
              f"{r['classification']}; paper's margin {r['margin']:.4g}, "
              f"p_high {r.get('controller.p_high_kpa'):.4g} kPa{flow}{narrow}")
    n_narrow = sum(_narrow(r) for r in best)
    if n_narrow and not args.check_fe:
        from ..section.frame import FrameDomain
        from ..section.models import SectionModel, model_error

        bar = model_error(SectionModel.FRAME, None, FrameDomain.SHORT_WALL.value)
        worst = "" if bar is None else f" (up to {100 * bar.max:.2g} % on the bench's designs like them)"
        print(f"  {n_narrow} of the {len(best)} best have a wall beside the magnet under the frame's beam "
              f"width, where its switching pressures are least certain{worst}: add --check-fe to "
              "screen them on the FE")
    if args.check_fe and best:
        _check_best_on_fe(spec, best, out)
    failed_builds = _build_best(spec, best, out) if args.build and best else 0
    if not args.no_report:
        from ..report.sweep_report import write_sweep_report

        paths = write_sweep_report(out)
        for p in paths:
            print(f"wrote {p}")
    store.close()
    if failed_builds:
        sys.stderr.write(f"mehpp sweep: {failed_builds} of {len(best)} --best builds failed (see above)\n")
        return 1
    return 0


def _sigterm_as_interrupt():
    """SIGTERM (e.g. a batch system's kill) ends the sweep like Ctrl-C: the CSV is written."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, handler)


def _store_meta(store, spec, hifi: bool) -> None:
    from ..provenance import code_hash, tool_version

    con = store.con
    con.execute("BEGIN")
    for k, v in (("hifi", str(int(hifi))), ("tool_version", tool_version()), ("code_hash", code_hash()),
                 ("spec_path", str(Path(spec.path).resolve())),
                 ("spec_raw", json.dumps(spec.raw, default=str)),
                 ("base_raw", json.dumps(spec.base_raw, default=str))):
        con.execute("INSERT OR IGNORE INTO meta VALUES (?, ?)", (k, v))
    con.execute("COMMIT")


def _summary(store) -> dict[str, Any]:
    con = store.con
    cols = store.columns

    def q(sql: str) -> int:
        return int(con.execute(sql).fetchone()[0] or 0)

    valid = q('SELECT COUNT(*) FROM results WHERE error IS NULL')
    passes = q('SELECT SUM("passes") FROM results') if "passes" in cols else 0
    peri = q('SELECT SUM("sequence.peristaltic") FROM results') if "sequence.peristaltic" in cols else 0
    out = {"valid": valid, "passes": passes, "peristaltic": peri,
           "errors": q("SELECT COUNT(*) FROM results WHERE error IS NOT NULL")}
    # the commonest error line, so a sweep whose points all fail for one reason says it
    top = con.execute("SELECT error, COUNT(*) AS n FROM results WHERE error IS NOT NULL "
                      "GROUP BY error ORDER BY n DESC, error LIMIT 1").fetchone()
    out["top_error"], out["top_error_count"] = (None, 0) if top is None else (str(top[0]), int(top[1]))
    if "flow.net_volume_ul" in cols:
        out["flow"] = q('SELECT COUNT("flow.net_volume_ul") FROM results')
        out["flow_refused"] = q('SELECT COUNT("flow.error") FROM results')
    else:
        out["flow"] = out["flow_refused"] = 0
    return out


def _narrow(row: dict) -> bool:
    """A frame-screened row whose wall beside the magnet is under frame.SHORT_WALL thicknesses."""
    from ..section.frame import FrameDomain
    from ..section.models import SectionModel

    return (row.get("section.model") == SectionModel.FRAME.value
            and row.get("section.error_bar.domain") == FrameDomain.SHORT_WALL.value)


def _check_best_on_fe(spec, best: list[dict], out: Path) -> None:
    """Screen the best designs again on the FE, print each comparison and write FE_CHECK_NAME."""
    from ..atomic import atomic_write_text
    from ..design import design_from_dict
    from ..provenance import code_hash
    from ..section.fe_check import check_designs, describe_checks

    designs = [design_from_dict(spec.point_raw(int(r["idx"]))) for r in best]
    labels = [f"best {k} (point {r['idx']})" for k, r in enumerate(best, 1)]

    def progress(k: int, n: int, label: str) -> None:
        sys.stderr.write(f"mehpp sweep: checking {label} on the FE ({k + 1} of {n}; about a minute "
                         "each the first time) ...\n")

    checks = check_designs(designs, labels, flow=spec.flow, progress=progress)
    summary = describe_checks(checks)
    for c in checks:
        print(f"  {c.line()}")
    print(f"  {summary}")
    body = {"spec_hash": spec.spec_hash, "code_hash": code_hash(),
            "points": [int(r["idx"]) for r in best], "summary": summary,
            "checks": [c.to_dict() for c in checks]}
    path = atomic_write_text(out / FE_CHECK_NAME, json.dumps(body, indent=2, allow_nan=False) + "\n")
    print(f"wrote {path}")


def _build_best(spec, best: list[dict], out: Path) -> int:
    """Build the best designs into <out>/best/; returns how many builds failed."""
    from ..atomic import atomic_dir
    from ..cad.build import CheckFailed, build, write_build
    from ..design import design_from_dict
    from ..errors import BadInput

    failed = 0
    for r in best:
        design = design_from_dict(spec.point_raw(int(r["idx"])))
        folder = out / "best" / design.content_hash[:12]
        try:
            result = build(design)
        except (BadInput, CheckFailed) as exc:
            print(f"  build of point {r['idx']} failed: {exc}")
            failed += 1
            continue
        with atomic_dir(folder) as stage:   # one unit, exactly what its manifest lists
            write_build(result, stage)
        print(f"  built point {r['idx']} into {folder}")
    return failed
