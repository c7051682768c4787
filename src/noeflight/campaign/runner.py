"""Fly a campaign: plan the flights, skip the finished ones, run the rest, record each row.

Runners
-------
- ``workers == 1``: in this process, one after the other (no pool to start).
- ``workers > 1`` (default: the cores this process may use): a ``ProcessPoolExecutor`` with the
  ``spawn`` start method. Spawn, not fork: the parent has threads (rich's refresh thread, numba's
  thread pool, a Dask client's event loop), and forking a process with threads can deadlock.
- ``scheduler="tcp://host:8786"``: the flights are handed to a running Dask distributed
  scheduler, as one task each; its workers need this package installed.

The flight function is injectable (``flight_fn``): a picklable callable ``FlightTask -> summary
dict``. The default, ``fly_task``, loads the scenario with the case's overrides and seed, flies
it with ``noeflight.sim.loop.fly`` and returns ``FlightResult.summary``. A flight that raises is
caught where it runs and comes back as a failed record (error and the traceback's last line);
the campaign goes on. Rows are stored as described in ``noeflight.campaign.rows``.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from noeflight.campaign import report, stats
from noeflight.campaign.rows import STATUS_FAILED, STATUS_OK, RowStore, flatten, flight_id
from noeflight.campaign.spec import FILE_KEY, CampaignSpec, load_spec
from noeflight.scenario.errors import ScenarioError

FLIGHTS_DIR = "flights"  # per-flight folders (keep_flights)
ERROR_TRACE_LINES = 6  # how much of a failed flight's traceback the row keeps


@dataclass(frozen=True)
class FlightTask:
    """Everything a worker needs to fly one flight (picklable, small)."""

    flight_id: str
    case: int
    flight: int  # 0 .. flights_per_case-1 within the case
    source: str  # built-in name or absolute scenario path, for load_scenario
    overrides: tuple[str, ...]  # KEY=VALUE, as --set
    seed: int
    flight_dir: str | None = None  # save the flight folder here (keep_flights), or None
    threads: int = 1  # threads the flight may use (the range sensor's ray casting)


@dataclass(frozen=True)
class FlightRecord:
    task: FlightTask
    status: str
    error: str
    summary: dict
    wall_s: float  # measured around the flight function, where it ran


FlightFn = Callable[[FlightTask], dict]
SeedResolver = Callable[[str, tuple[str, ...]], int]


def fly_task(task: FlightTask) -> dict:
    """The real flight: load the scenario (overrides, seed), fly it, optionally save the folder."""
    from noeflight.scenario.load import load_scenario
    from noeflight.sim.loop import fly

    scenario = load_scenario(task.source, task.overrides, seed=task.seed)
    result = fly(scenario, sensor_threads=task.threads)
    if task.flight_dir is not None:
        result.save(Path(task.flight_dir))
    return result.summary


def scenario_base_seed(source: str, overrides: tuple[str, ...]) -> int:
    """The seed of the scenario as the spec names it; loading it also validates the case."""
    from noeflight.scenario.load import load_scenario

    return int(load_scenario(source, overrides).seed)


def execute(task: FlightTask, flight_fn: FlightFn) -> FlightRecord:
    """Run one flight where the worker is; never raises for the flight's own errors."""
    t0 = time.perf_counter()
    try:
        summary = flight_fn(task)
    except Exception as exc:
        tb = traceback.format_exception(exc)
        tail = "".join(tb[-ERROR_TRACE_LINES:]).strip()
        err = f"{type(exc).__name__}: {exc}\n{tail}"
        return FlightRecord(task, STATUS_FAILED, err, {}, time.perf_counter() - t0)
    return FlightRecord(task, STATUS_OK, "", dict(summary), time.perf_counter() - t0)


# ------------------------------------------------------------------------------- planning
def _column_value(values: tuple[object, ...], v: object) -> object:
    """One type per swept column: all-number lists as float if any is a float; mixed as text."""
    kinds = {type(x) for x in values}
    if kinds <= {int, float}:
        return float(v) if float in kinds else v
    if len(kinds) > 1:
        return str(v)
    return v


@dataclass(frozen=True)
class PlannedFlight:
    task: FlightTask
    columns: dict  # the row's identity and swept values


def plan(
    spec: CampaignSpec, out_dir: Path, resolver: SeedResolver, keep_flights: bool
) -> list[PlannedFlight]:
    """Every flight of the spec, in (case, flight) order. Validates every case with ``resolver``.

    Raises ``ScenarioError`` with every problem found (prefixed by the spec file and the case).
    """
    sweep_lists = dict(spec.sweep)
    if spec.uses_files:
        sweep_lists[FILE_KEY] = spec.source_labels
    problems: list[str] = []
    out: list[PlannedFlight] = []
    seeds: dict[tuple[str, tuple[str, ...]], int] = {}
    bad_sources: set[str] = set()
    for src, label in zip(spec.sources, spec.source_labels, strict=True):
        try:  # the scenario itself, before any case: a missing or broken file is said once
            seeds[(src, ())] = int(resolver(src, ()))
        except ScenarioError as exc:
            bad_sources.add(src)
            key = f"files[{spec.source_labels.index(label)}]" if spec.uses_files else "base"
            problems += [f"{spec.path.name}: {key}: {line}" for line in exc.problems]
    for case in spec.cases():
        if case.source in bad_sources:
            continue
        ov = case.overrides
        try:
            if (case.source, ov) not in seeds:
                seeds[(case.source, ov)] = int(resolver(case.source, ov))
        except ScenarioError as exc:
            for line in exc.problems:
                msg = f"{spec.path.name}: case {case.index} ({case.label}): {line}"
                if msg not in problems:
                    problems.append(msg)
            continue
        base = seeds[(case.source, ov)]
        src_label = dict(case.values).get(FILE_KEY, spec.source_labels[0])
        for i in range(spec.flights_per_case):
            seed = base + i  # cli.md: seeds are the base scenario's seed + 0, 1, ... N-1
            fid = flight_id(src_label, ov, seed)
            fdir = None
            if keep_flights:
                fdir = str(out_dir / FLIGHTS_DIR / f"case{case.index:03d}-seed{seed}")
            task = FlightTask(fid, case.index, i, case.source, ov, seed, fdir)
            cols = {
                "flight_id": fid,
                "case": case.index,
                "case_label": case.label,
                "flight": i,
                "seed": seed,
            }
            for k, v in case.values:
                cols[k] = _column_value(tuple(sweep_lists[k]), v)
            out.append(PlannedFlight(task, cols))
    if problems:
        raise ScenarioError(problems)
    return out


def make_row(pf: PlannedFlight, rec: FlightRecord) -> dict:
    row = dict(pf.columns)
    row["status"] = rec.status
    row["error"] = rec.error
    row["task_wall_s"] = float(rec.wall_s)
    for k, v in flatten(rec.summary).items():
        if k in row:  # a summary key never overwrites the row's identity
            k = f"summary_{k}"
        row[k] = v
    return row


# ------------------------------------------------------------------------------- progress
class Progress:
    """``mode``: "bar" (rich: done/total, failures, ETA), "lines" (one line per flight), "off"."""

    def __init__(self, mode: str, total: int, already: int) -> None:
        self.mode = mode
        self.total = total
        self.done = already
        self.failed = 0
        self._bar = None
        if mode == "bar":
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(
                TextColumn("flights"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("[red]{task.fields[failed]} failed"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
            )
            self._bar.start()
            self._task = self._bar.add_task("flights", total=total, completed=already, failed=0)
        elif mode == "lines" and already:
            print(f"{already}/{total} flights already in the results; flying the rest", flush=True)

    def advance(self, rec: FlightRecord) -> None:
        self.done += 1
        if rec.status != STATUS_OK:
            self.failed += 1
        if self._bar is not None:
            self._bar.update(self._task, advance=1, failed=self.failed)
        elif self.mode == "lines":
            t = rec.task
            what = rec.summary.get("outcome", "?") if rec.status == STATUS_OK else "FAILED"
            if rec.status != STATUS_OK:
                what += ": " + rec.error.splitlines()[0]
            print(
                f"{self.done}/{self.total} case {t.case} seed {t.seed}: {what} "
                f"({rec.wall_s:.1f} s)",
                flush=True,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


def _progress_mode(progress: bool | str | None) -> str:
    if progress is None:
        return "bar" if sys.stdout.isatty() else "lines"
    if progress is True:
        return "bar"
    if progress is False:
        return "off"
    if progress not in ("bar", "lines", "off"):
        raise ValueError(f"progress must be bar, lines, off, True, False or None: {progress!r}")
    return progress


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


# -------------------------------------------------------------------------------- running
def _run_serial(tasks, flight_fn, on_done):
    for t in tasks:
        on_done(execute(t, flight_fn))


def _run_pool(tasks, flight_fn, workers, on_done):
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending = {pool.submit(execute, t, flight_fn) for t in tasks}
        old_term = _sigterm_raises()
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    on_done(fut.result())
        except BaseException:
            # Ctrl-C, a `kill` (SIGTERM) or an error: the flights in the air are lost (their
            # rows were never written) and the workers are stopped with the campaign, not
            # left flying on as orphans.
            pool.shutdown(wait=False, cancel_futures=True)
            _stop_workers(pool)
            raise
        finally:
            _sigterm_restore(old_term)


def _sigterm_raises():
    """In the main thread, make SIGTERM raise SystemExit (status 143) instead of ending the
    process at once, so that ``_run_pool`` can stop its workers. Returns the old handler (or
    None when not in the main thread, where signals cannot be handled)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def _raise(signum, frame):
        raise SystemExit(128 + signum)

    return signal.signal(signal.SIGTERM, _raise)


def _sigterm_restore(old) -> None:
    import signal

    if old is not None:
        signal.signal(signal.SIGTERM, old)


def _stop_workers(pool) -> None:
    """Terminate the pool's worker processes (a worker mid-flight would otherwise finish it,
    and one waiting for work could wait for ever once the campaign is gone)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(5.0)


def _run_dask(tasks, flight_fn, scheduler, on_done):
    from distributed import Client, as_completed

    with Client(scheduler) as client:
        futs = {client.submit(execute, t, flight_fn, pure=False): t for t in tasks}
        try:
            for fut in as_completed(futs):
                try:
                    rec = fut.result()
                except Exception as exc:  # the worker died under the flight (e.g. KilledWorker)
                    err = f"{type(exc).__name__}: {exc}"
                    rec = FlightRecord(futs[fut], STATUS_FAILED, err, {}, 0.0)
                on_done(rec)
        except BaseException:
            client.cancel(list(futs))
            raise


@dataclass
class CampaignResult:
    out_dir: Path
    spec: CampaignSpec
    table: pa.Table  # results.parquet as written: this spec's flights, (case, flight) order
    cases: list[stats.GroupStats]
    marginals: dict[str, list[stats.GroupStats]]
    flown: int  # flights flown by this call
    skipped: int  # flights that were already in DIR
    failed: int  # failed rows in the table (this call's and earlier)
    summary_md: Path
    plots: list[Path] = field(default_factory=list)

    def print_summary(self, console=None) -> None:
        from rich.console import Console

        console = console or Console()
        console.print(report.rich_table(self.cases, f"campaign {self.spec.name}", console.width))


def run_campaign(
    spec_path: str | Path,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_flights: bool = False,
    progress: bool | str | None = None,
    *,
    flight_fn: FlightFn = fly_task,
    resolver: SeedResolver = scenario_base_seed,
    retry_failed: bool = False,
) -> CampaignResult:
    """Fly every flight of the spec that ``out_dir`` does not hold yet; summarise all of them.

    ``progress``: None = a rich bar on a terminal, one line per flight otherwise; True/"bar",
    "lines", False/"off". ``retry_failed``: fly again the flights recorded as failed.
    Raises ``ScenarioError`` (before anything flies) when the spec or any case is refused.
    """
    spec = load_spec(spec_path)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ScenarioError([f"--out: {out} is a file, not a folder"])
    planned = plan(spec, out, resolver, keep_flights)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        raise ScenarioError([f"--out: cannot create the folder {out}: {why}"]) from None
    store = RowStore(out)
    for aside in store.set_aside:
        print(
            f"{aside.with_suffix('')}: not a readable row; set aside as {aside.name}, "
            "its flight is flown again",
            file=sys.stderr,
            flush=True,
        )
    ids = {pf.task.flight_id for pf in planned}

    def wanted(pf: PlannedFlight) -> bool:
        row = store.rows.get(pf.task.flight_id)
        return row is None or (retry_failed and row.get("status") != STATUS_OK)

    todo = [pf for pf in planned if wanted(pf)]
    by_id = {pf.task.flight_id: pf for pf in todo}
    mode = _progress_mode(progress)
    bar = Progress(mode, len(planned), len(planned) - len(todo))

    def on_done(rec: FlightRecord) -> None:
        store.add(make_row(by_id[rec.task.flight_id], rec), rewrite=False)
        store.write_results(ids)
        bar.advance(rec)

    n_workers = default_workers() if workers is None else int(workers)
    if n_workers < 1:
        raise ValueError("workers must be at least 1")
    # The cores are shared out: a lone local worker may ray-cast on all of them; pool and Dask
    # workers get one thread each (a worker per core already keeps every core busy).
    threads = max(1, default_workers()) if scheduler is None and n_workers == 1 else 1
    tasks = [dataclasses.replace(pf.task, threads=threads) for pf in todo]
    try:
        if not tasks:
            pass
        elif scheduler is not None:
            _run_dask(tasks, flight_fn, scheduler, on_done)
        elif n_workers == 1 or len(tasks) == 1:
            _run_serial(tasks, flight_fn, on_done)
        else:
            _run_pool(tasks, flight_fn, min(n_workers, len(tasks)), on_done)
    finally:
        bar.close()

    table = store.write_results(ids)
    rows = table.to_pylist()
    cases = stats.case_stats(rows)
    marginals = {k: stats.marginal_stats(rows, k) for k in spec.swept_keys}
    n_failed = sum(1 for r in rows if r["status"] != STATUS_OK)
    note = (
        f"Spec `{spec.path.name}`: {len(spec.cases())} cases x {spec.flights_per_case} "
        f"flights; {n_failed} failed."
    )
    md = report.markdown(cases, f"Campaign {spec.name}", note)
    for k, gs in marginals.items():
        md += "\n" + report.markdown(gs, f"By {k}", level=2)
    summary_md = out / report.SUMMARY_MD
    summary_md.write_text(md)
    plots = [report.plot_against(k, gs, out / report.plot_name(k)) for k, gs in marginals.items()]
    result = CampaignResult(
        out_dir=out,
        spec=spec,
        table=table,
        cases=cases,
        marginals=marginals,
        flown=len(tasks),
        skipped=len(planned) - len(tasks),
        failed=n_failed,
        summary_md=summary_md,
        plots=plots,
    )
    if mode != "off":
        result.print_summary()
    return result
