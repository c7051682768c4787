"""`noe fly` as a whole process against its loop, and the guidance cycle on steep hills.

Printed, each as a ratio of two things measured in this run, back to back:

- ``noe fly fig6`` timed from outside (a fresh process: imports, world, flight, pictures,
  report) against the loop alone (the same process's ``summary.json``: wall time less the
  set-up). Goal: within 1.3x.
- Campaign throughput on fig6: ``noe campaign`` of ``CAMPAIGN_FLIGHTS`` fig6 flights (seeds
  0..N-1 of the base) on 2 workers, timed from outside (pool start-up included), as flights
  per hour.
- The steep wooded hills (``noeflight.scenario.families.hills_scene(1)``), flown in this
  process with the default sensor pipeline: guidance seconds per guidance cycle with the
  packet caster (its GIL-free thread) and with ``sensor.ray_caster = "embreex"`` (a pool
  thread casting in Python), and the loop's real-time factor of each. Same flight bit for bit.
- The pictures and report.html of the fig6 flight (``viz.report.write_outputs``, on its
  ``picture_processes`` forked workers), flown and drawn in a fresh process: wall and CPU
  seconds (the process and its workers; on a shared machine the CPU is the steadier number).

``--before REV``: the same `noe fly` and hills measurements on the source of git revision REV
(``git archive REV src``, in a temporary folder), alternated with this tree's, so that both
see the same machine load. The first run of a tree compiles its numba functions: each
measurement is taken ``REPEAT`` times after one warm-up and the best is printed.

Run: .venv/bin/python benchmarks/bench_fly.py [--before main] [--quick]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REPEAT = 2

HILLS = """
import json, sys
from noeflight.scenario.families import hills_scene
from noeflight.scenario.load import scenario_from_dict, scenario_to_dict
from noeflight.sim.loop import fly
out = {}
for caster in sys.argv[1:]:
    d = scenario_to_dict(hills_scene(1).scenario)
    if caster != "default":
        d.setdefault("sensor", {})["ray_caster"] = caster
    r = fly(scenario_from_dict(d))
    s = r.summary
    cycles = r.log.num_rows // 2 + 1  # guidance at 10 Hz, the log at 20 Hz
    loop = s["wall_time_s"] - s["timing_s"]["setup"]
    out[caster] = {"guidance_per_cycle_ms": 1e3 * s["timing_s"]["guidance"] / cycles,
                   "loop_rtf": s["flight_time_s"] / loop, "outcome": s["outcome"],
                   "flight_time_s": s["flight_time_s"]}
print(json.dumps(out))
"""


PICTURES = """
import json, os, sys, tempfile, time
from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly
from noeflight.viz.report import write_outputs
r = fly(load_scenario("fig6"))
with tempfile.TemporaryDirectory() as out:
    t0, c0 = time.perf_counter(), os.times()
    write_outputs(r, out)
    t1, c1 = time.perf_counter(), os.times()
    size = os.path.getsize(os.path.join(out, "report.html"))
print(json.dumps({"wall_s": t1 - t0, "cpu_s": sum(c1[:4]) - sum(c0[:4]), "report_bytes": size}))
"""


def pictures(src: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    r = subprocess.run([sys.executable, "-c", PICTURES], env=env, check=True, capture_output=True)
    return json.loads(r.stdout.decode().strip().splitlines()[-1])


def fly_outside(src: Path, out: Path) -> tuple[float, float, float]:
    """(whole process wall s, loop alone wall s, flight s) of `noe fly fig6` on ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src))
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "noeflight.cli", "fly", "fig6", "--out", str(out), "--quiet"],
        env=env,
        check=True,
    )
    whole = time.perf_counter() - t0
    s = json.loads((out / "summary.json").read_text())
    return whole, s["wall_time_s"] - s["timing_s"]["setup"], s["flight_time_s"]


CAMPAIGN_FLIGHTS = 6


def campaign_outside(src: Path, folder: Path) -> float:
    """Flights per hour of a fresh `noe campaign` of CAMPAIGN_FLIGHTS fig6 flights on 2
    workers (``src``'s code), timed from outside."""
    folder.mkdir(parents=True, exist_ok=True)
    spec = folder / "spec.toml"
    spec.write_text(f'base = "fig6"\nflights_per_case = {CAMPAIGN_FLIGHTS}\n')
    out = folder / "out"
    subprocess.run(["rm", "-rf", str(out)], check=True)
    env = dict(os.environ, PYTHONPATH=str(src))
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "noeflight.cli", "campaign", str(spec), "--out", str(out),
         "--workers", "2"],
        env=env, check=True, capture_output=True,
    )  # fmt: skip
    return CAMPAIGN_FLIGHTS * 3600.0 / (time.perf_counter() - t0)


def hills(src: Path, casters: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    r = subprocess.run(
        [sys.executable, "-c", HILLS, *casters], env=env, check=True, capture_output=True
    )
    return json.loads(r.stdout.decode().strip().splitlines()[-1])


def main(argv: list[str]) -> None:
    repeat = 1 if "--quick" in argv else REPEAT
    trees = {"this tree": ROOT / "src"}
    tmp = tempfile.TemporaryDirectory()
    if "--before" in argv:
        rev = argv[argv.index("--before") + 1]
        arch = subprocess.run(["git", "archive", rev, "src"], cwd=ROOT, capture_output=True)
        subprocess.run(["tar", "-x", "-C", tmp.name], input=arch.stdout, check=True)
        trees[f"before ({rev})"] = Path(tmp.name) / "src"
    load = os.getloadavg()[0]
    print(f"load average at start: {load:.2f} (2 cores; above 1 the machine is shared)")
    with tmp:
        for src in trees.values():  # warm-up: numba compiles or loads its cache
            fly_outside(src, Path(tmp.name) / "warm")
        best: dict[str, tuple[float, float, float]] = {}
        for _ in range(repeat):
            for label, src in trees.items():
                run = fly_outside(src, Path(tmp.name) / "out")
                if label not in best or run[0] < best[label][0]:
                    best[label] = run
        for label, (w, loop, flight) in best.items():
            print(
                f"noe fly fig6, {label}: whole process {w:.2f} s, loop alone {loop:.2f} s: "
                f"{w / loop:.2f}x (goal <= 1.3x); the loop {flight / loop:.1f}x real time"
            )
        rates: dict[str, float] = {}
        for _ in range(repeat):
            for label, src in trees.items():
                rate = campaign_outside(src, Path(tmp.name) / "campaign")
                rates[label] = max(rates.get(label, 0.0), rate)
        for label, rate in rates.items():
            print(
                f"campaign of {CAMPAIGN_FLIGHTS} fig6 flights on 2 workers, {label}: "
                f"{rate:.0f} flights per hour"
            )
        for label, src in trees.items():
            casters = ["default", "embreex"] if label == "this tree" else ["default"]
            runs = [hills(src, casters) for _ in range(repeat)]
            for c in casters:
                g = min(r[c]["guidance_per_cycle_ms"] for r in runs)
                rtf = max(r[c]["loop_rtf"] for r in runs)
                o = runs[0][c]
                print(
                    f"steep hills (hills_scene(1)), {label}, caster {c}: guidance {g:.3f} ms "
                    f"per cycle, loop {rtf:.1f}x real time ({o['outcome']}, "
                    f"{o['flight_time_s']:.1f} s)"
                )
        drawn: dict[str, list[dict]] = {label: [] for label in trees}
        for _ in range(repeat):
            for label, src in trees.items():
                drawn[label].append(pictures(src))
        for label, runs in drawn.items():
            wall = min(r["wall_s"] for r in runs)
            cpu = min(r["cpu_s"] for r in runs)
            print(
                f"fig6 pictures and report (write_outputs), {label}: {wall:.2f} s wall, "
                f"{cpu:.2f} s CPU, report.html {runs[0]['report_bytes'] / 1e6:.1f} MB"
            )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
