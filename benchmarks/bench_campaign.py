"""Campaign throughput: flights per hour on 1 and 2 workers, and the machinery's overhead.

Until the closed loop (noeflight.sim.loop.fly) lands, the flights are a CPU-bound stand-in
of known cost (``StandInFlight(work_iters=...)``, pure-Python work calibrated here to
``FLIGHT_S`` seconds), which is what a real flight is to the pool: one core busy for a while.

Printed:
- flights/hour with 1 worker (in process) and with 2 workers (spawn pool, its start-up
  included), and the scaling efficiency rate_2 / (2 rate_1). Target >= 90 %.
- per-flight overhead of the machinery (planning, one row file, the results.parquet rewrite,
  progress) against calling the flight function directly; target < 1 % of a flight.
- the cost of one row added to a campaign folder that already holds N rows (the
  results.parquet rewrite grows with N).
Run: ``.venv/bin/python benchmarks/bench_campaign.py``
"""

from __future__ import annotations

import dataclasses
import os
import resource
import tempfile
import time
from pathlib import Path

from noeflight.campaign.rows import RowStore
from noeflight.campaign.runner import FlightTask, run_campaign
from noeflight.testing import StandInFlight, busy_work, standin_base_seed, standin_summary

FLIGHT_S = 2.0  # stand-in flight duration (a fig6 flight: ~400 s simulated at >= 50x = ~8 s)
FLIGHTS = 12  # per throughput run
CALIBRATION_ITERS = 2_000_000


def calibrate(target_s: float) -> int:
    t0 = time.perf_counter()
    busy_work(CALIBRATION_ITERS)
    dt = time.perf_counter() - t0
    return int(CALIBRATION_ITERS * target_s / dt)


def spec_file(d: Path, flights: int) -> Path:
    p = d / "bench.toml"
    p.write_text(f'base = "fig6"\nflights_per_case = {flights}\n')
    return p


def _cpu_s() -> float:
    """CPU seconds of this process and of its finished children (the pool's workers)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


LAST_CORES = [0.0]  # CPU seconds per wall second of the last campaign_wall


def campaign_wall(fn, flights: int, workers: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        spec = spec_file(Path(d), flights)
        c0 = _cpu_s()
        t0 = time.perf_counter()
        run_campaign(
            spec,
            Path(d) / "out",
            workers=workers,
            progress="off",
            flight_fn=fn,
            resolver=standin_base_seed,
        )
        wall = time.perf_counter() - t0
        LAST_CORES[0] = (_cpu_s() - c0) / wall
        return wall


REAL_FLIGHTS = 4  # real fig6 flights per throughput run (about 20-30 s each on one core)


def fly_one_thread(task):
    """The campaign's own flight function with the sensor on one thread, as every pool
    worker flies: one core per flight, so 1 and 2 workers compare like for like."""
    from noeflight.campaign.runner import fly_task

    return fly_task(dataclasses.replace(task, threads=1))


def real_fig6(flights: int) -> None:
    """Flights per hour for real fig6 flights (the closed loop, sim.loop.fly) on 1 and 2
    workers, the scaling efficiency, and the machinery's share of a real flight."""
    from noeflight.scenario import load_scenario
    from noeflight.sim.loop import fly

    with tempfile.TemporaryDirectory() as d:
        spec = spec_file(Path(d), flights)
        walls = {}
        for label, workers, fn in (
            ("1 worker, one core", 1, fly_one_thread),
            ("2 workers, one core each", 2, fly_one_thread),
            ("1 worker, both cores (the default for workers=1)", 1, None),
        ):
            kw = {"flight_fn": fn} if fn is not None else {}
            t0 = time.perf_counter()
            res = run_campaign(
                spec, Path(d) / f"out{len(walls)}", workers=workers, progress="off", **kw
            )
            walls[label] = time.perf_counter() - t0
            assert not res.failed, res.failed
            rate = flights / walls[label] * 3600.0
            print(f"real fig6, {label}: {flights} flights in {walls[label]:.1f} s = {rate:.0f}/h")
    r1 = flights / walls["1 worker, one core"]
    r2 = flights / walls["2 workers, one core each"]
    print(f"real fig6 scaling efficiency on 2 workers: {100 * r2 / (2 * r1):.1f} % (>= 90 %)")
    # one flight called directly on one core, as a worker flies it (the seed of flight 0)
    sc = load_scenario("fig6")
    t0 = time.perf_counter()
    fly(sc, sensor_threads=1)
    direct = time.perf_counter() - t0
    per = walls["1 worker, one core"] / flights
    print(
        f"real fig6: {per:.2f} s per flight in the campaign vs {direct:.2f} s direct: "
        f"{100 * (per - direct) / direct:+.2f} % (machinery, plus run-to-run noise)"
    )


def main() -> None:
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores; > 0.5 means shared)")
    iters = calibrate(FLIGHT_S)
    fn = StandInFlight(work_iters=iters)
    # Direct calls: the reference for the overhead.
    tasks = [FlightTask(f"x{i}", 0, i, "fig6", (), 100 + i) for i in range(4)]
    t0 = time.perf_counter()
    for t in tasks:
        fn(t)
    direct_s = (time.perf_counter() - t0) / len(tasks)
    print(f"stand-in flight: {direct_s:.3f} s ({iters} iterations)")

    w1 = campaign_wall(fn, FLIGHTS, workers=1)
    cores1 = LAST_CORES[0]
    w2 = campaign_wall(fn, FLIGHTS, workers=2)
    cores2 = LAST_CORES[0]
    rate1 = FLIGHTS / w1 * 3600.0
    rate2 = FLIGHTS / w2 * 3600.0
    print(f"1 worker : {FLIGHTS} flights in {w1:.2f} s = {rate1:.0f} flights/h")
    print(f"2 workers: {FLIGHTS} flights in {w2:.2f} s = {rate2:.0f} flights/h")
    print(f"scaling efficiency on 2 workers: {100 * rate2 / (2 * rate1):.1f} % (target >= 90 %)")
    print(
        f"cores obtained (CPU s per wall s): {cores1:.2f} with 1 worker, {cores2:.2f} with 2; "
        "below 1.0 / 2.0 the machine is shared and the efficiency above is the machine's"
    )

    # Overhead per flight: campaign (1 worker) minus the direct flights, per flight. The
    # end-of-campaign summary (table, summary.md, plots) is once per campaign: shown apart.
    per_flight_campaign = w1 / FLIGHTS
    overhead = per_flight_campaign - direct_s
    print(
        f"campaign per flight {per_flight_campaign:.3f} s vs direct {direct_s:.3f} s: "
        f"overhead {1000 * overhead:.1f} ms = {100 * overhead / direct_s:.2f} % of a flight "
        "(includes the once-per-campaign summary and plots, spread over the flights)"
    )
    zero = StandInFlight()
    n_fast = 50
    fixed = campaign_wall(zero, 1, workers=1)
    many = campaign_wall(zero, n_fast, workers=1)
    per_row = (many - fixed) / (n_fast - 1)
    print(
        f"machinery alone: {1000 * per_row:.1f} ms per flight (zero-cost flights), "
        f"{1000 * fixed:.0f} ms once per campaign (plan, summary, plots); "
        f"{100 * per_row / FLIGHT_S:.2f} % of a {FLIGHT_S:.0f} s flight, "
        f"{100 * per_row / 8.0:.2f} % of an 8 s fig6 flight"
    )

    # One row added to a folder holding N rows (row file + results.parquet rewrite).
    base = {
        "case": 0,
        "case_label": "c",
        "status": "ok",
        "error": "",
        "task_wall_s": 1.0,
    }
    with tempfile.TemporaryDirectory() as d:
        store = RowStore(d)
        n_have = 0
        for target in (10, 100, 1000):
            while n_have < target:
                s = standin_summary("fig6", (), n_have)
                row = {"flight_id": f"f{n_have:06d}", **base, "flight": n_have, "seed": n_have}
                row.update({k: v for k, v in s.items() if not isinstance(v, dict | list)})
                store.add(row, rewrite=False)
                n_have += 1
            t0 = time.perf_counter()
            reps = 5
            for _ in range(reps):
                store.write_results()
            dt = (time.perf_counter() - t0) / reps
            print(f"results.parquet rewrite with {target:5d} rows: {1000 * dt:.1f} ms")
    real_fig6(REAL_FLIGHTS)


if __name__ == "__main__":
    main()
