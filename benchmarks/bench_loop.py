"""Where the time of a closed-loop ``fig6`` flight goes.

Flies the built-in fig6 (300 trees on hills, ~1 km, the paper's 128 x 128 sensor at 10 Hz)
through ``noeflight.sim.loop.fly`` and prints, per flight: the real-time factor of the whole
run (``summary["realtime_factor"]``: setup included, as ``noe fly`` reports it) and of the
loop alone, the stage breakdown of ``summary["timing_s"]`` in seconds and %, and the cost per
call of each stage. Then the guidance cycle split into its parts (a separate flight with
timers around them: their overhead is in that flight only).

Each configuration is flown REPEAT times and the best is printed with the spread (the machine
is shared: timings are noisy). Every flight of a configuration must be the same flight bit
for bit (checked: the log's bytes): a benchmark that changed the result would be worthless.

Run: .venv/bin/python benchmarks/bench_loop.py [--quick]
"""

from __future__ import annotations

import hashlib
import math
import sys
import time

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly

SCENARIO = "fig6"
REPEAT = 2
STAGES = ("sensing", "database", "guidance", "autopilot", "plant", "judge", "logging")


def log_digest(result) -> str:
    h = hashlib.sha256()
    for name in result.log.column_names:
        col = result.log.column(name)
        if name == "mode":
            h.update("|".join(col.to_pylist()).encode())
        else:
            h.update(col.to_numpy().tobytes())
    return h.hexdigest()[:16]


def calls(result, scenario) -> dict[str, int]:
    """How many times each stage ran (from the rates and the flight time)."""
    t = result.summary["flight_time_s"]
    base = scenario.sim.base_rate_hz
    n_base = int(round(t * base)) + 1
    n_sensor = int(math.floor(t * scenario.sensor_params().rate_hz + 1e-9)) + 1
    n_guid = int(math.floor(t * scenario.guidance_params().rate_hz + 1e-9)) + 1
    n_log = result.log.num_rows
    return {
        "sensing": n_sensor,
        "database": n_sensor,
        "guidance": n_guid,
        "autopilot": n_base,
        "plant": n_base,
        "judge": n_base,
        "logging": n_log,
    }


def fly_config(label: str, repeat: int, **kw):
    sc = load_scenario(SCENARIO)
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = fly(sc, **kw)
        runs.append((time.perf_counter() - t0, r))
    digests = {log_digest(r) for _, r in runs}
    walls = sorted(w for w, _ in runs)
    wall, best = min(runs, key=lambda wr: wr[0])
    s = best.summary
    T = s["timing_s"]
    loop_wall = s["wall_time_s"] - T["setup"]
    flight = s["flight_time_s"]
    print(f"--- {label}: {SCENARIO} {s['outcome']}, {flight:.1f} s of flight")
    print(
        f"    whole run {s['wall_time_s']:.2f} s: realtime_factor {s['realtime_factor']:.1f}x"
        f" (runs: {', '.join(f'{flight / w:.1f}x' for w in walls)}); loop alone "
        f"{loop_wall:.2f} s: {flight / loop_wall:.1f}x; setup {T['setup']:.2f} s"
    )
    print(f"    same flight bit for bit in every run: {len(digests) == 1} ({digests.pop()})")
    n = calls(best, sc)
    other = loop_wall - sum(T[k] for k in STAGES)
    print(f"    {'stage':<10} {'s':>7} {'% loop':>7} {'calls':>7} {'us/call':>9}")
    for k in STAGES:
        print(
            f"    {k:<10} {T[k]:7.3f} {100 * T[k] / loop_wall:6.1f}% {n[k]:7d}"
            f" {1e6 * T[k] / max(n[k], 1):9.1f}"
        )
    print(f"    {'other':<10} {other:7.3f} {100 * other / loop_wall:6.1f}%   (loop bookkeeping)")
    return best


def guidance_parts() -> None:
    """One flight with timers around the guidance cycle's parts."""
    import noeflight.guidance.guidance as G

    acc: dict[str, list[float]] = {}

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                rec = acc.setdefault(name, [0.0, 0])
                rec[0] += time.perf_counter() - t0
                rec[1] += 1

        return wrapper

    saved = {n: getattr(G, n) for n in ("compute_range_map", "corridor_free_length")}
    saved_sel = G.PathSelector.update
    saved_prof = G._GuidanceBase._profile
    saved_ref = G._GuidanceBase._reference
    try:
        for n, fn in saved.items():
            setattr(G, n, timed(n, fn))
        G.PathSelector.update = timed("path selection (Fig. 3)", saved_sel)
        G._GuidanceBase._profile = timed("altitude profile (Fig. 4)", saved_prof)
        G._GuidanceBase._reference = timed("reference point", saved_ref)
        r = fly(load_scenario(SCENARIO))
    finally:
        for n, fn in saved.items():
            setattr(G, n, fn)
        G.PathSelector.update = saved_sel
        G._GuidanceBase._profile = saved_prof
        G._GuidanceBase._reference = saved_ref
    total = r.summary["timing_s"]["guidance"]
    print(f"--- guidance cycle by part (timed flight; guidance {total:.3f} s in all)")
    for name, (t, c) in sorted(acc.items(), key=lambda kv: -kv[1][0]):
        share = 100 * t / total
        print(f"    {name:<28} {t:7.3f} s {share:5.1f}% {c:6d} calls {1e6 * t / c:8.1f} us")


def main(argv: list[str]) -> None:
    repeat = 1 if "--quick" in argv else REPEAT
    fly_config("default (sensor pipeline on, sensor_threads=2)", repeat)
    fly_config(
        "no pipeline (sim.sensor_pipeline = false: a different flight)",
        repeat,
        sensor_pipeline=False,
    )
    fly_config("no pipeline, sensor on one thread", repeat, sensor_pipeline=False, sensor_threads=1)
    guidance_parts()


if __name__ == "__main__":
    main(sys.argv[1:])
