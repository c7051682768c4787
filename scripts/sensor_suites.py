#!/usr/bin/env python
"""Four sensor suites side by side on the safety battery, and the wire-detection distance.

    .venv/bin/python scripts/sensor_suites.py                      # the default subset
    .venv/bin/python scripts/sensor_suites.py --stride 1 --hills 6 # the whole battery
    .venv/bin/python scripts/sensor_suites.py --out rows.json --workers 2
    .venv/bin/python scripts/sensor_suites.py --spec examples/campaigns/battery/fig7_family.toml \
        --seeds 20 --law paper --no-wires  # a campaign spec's scenes instead of the battery

Suites (docs/sensing.md, "The sensor suite"): ``ideal`` (the paper's 128 x 128 sensor, the
default [sensor]), ``passive`` (motion-stereo ranging alone), ``passive+fixed`` (plus a
laser fixed to the body, ``steered = false``) and ``passive+steered`` (plus the laser the
guidance points), both lasers at ``max_duty`` (10 %), and ``passive+steered-first`` (the
steered laser emitting in its first frame, then in 9 % of its frames: at most 10 % over any
flight of 10 s or more).

Scenes: with ``--spec`` (repeatable), the cases of each campaign spec (the evidence battery of
examples/campaigns/battery/), its first ``--seeds`` seeds per case, as ``noe campaign`` would
fly them (the case's overrides, seed = the base seed + 0, 1, ...), only the cases whose swept
``guidance.law`` is ``--law``; the family of a row is the spec's name. Otherwise the battery
of ``noeflight.scenario.families`` thinned to every ``--stride``-th scene of each family
(hills: the first ``--hills`` seeds), so that the four suites fly in well under an hour on a
loaded 2-core machine (the default: 40 scenes x 4 suites), plus the wire scenes: a
straight route across a wire of 1 or 2 cm radius strung between two poles 50 m apart, at 8 or
15 m, flown once per suite and seed. The distance of first detection is the helicopter's
distance (along the route) to the wire when a database cell on the wire's span, away from
the poles, first holds a height within ``WIRE_DETECT_BAND_M`` of the wire's.

Per suite: reached (success) and collisions with 95 % Wilson intervals, flights with a near
miss (Wilson), path length over nominal (reached flights: the distance flown over the
progress made along the route, 1 = the route itself; mean with a 95 % normal interval),
emission fraction (mean, 95 % normal interval), and the wire-detection distances.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from multiprocessing import Pool

import numpy as np

from noeflight.campaign.spec import load_spec
from noeflight.campaign.stats import wilson_interval
from noeflight.scenario.families import FAMILIES, Scene
from noeflight.scenario.load import load_scenario, scenario_from_dict, scenario_to_dict
from noeflight.sim.loop import flight_cycles, prepare

LASER_DUTY = 0.1
SUITES: dict[str, list[dict] | None] = {
    "ideal": None,
    "passive": [{"kind": "passive"}],
    "passive+fixed": [
        {"kind": "passive"},
        {"kind": "laser", "steered": False, "max_duty": LASER_DUTY},
    ],
    "passive+steered": [
        {"kind": "passive"},
        {"kind": "laser", "steered": True, "max_duty": LASER_DUTY},
    ],
    # the steered laser allowed to emit in its first frame, then in 9 % of its frames: its
    # duty over a flight of N frames is at most 0.09 + 1 / N, within 10 % from 100 frames on
    # (10 s at 10 Hz); a start at speed needs the way ahead measured before the first budget
    # accrues (ahead-pole-20m: passive ranging has no baseline along the direction of travel)
    "passive+steered-first": [
        {"kind": "passive"},
        {"kind": "laser", "steered": True, "max_duty": LASER_DUTY - 0.01, "budget_at_start": 1.0},
    ],
    # not in the default run: 10 % plus the first frame (over 10 % in short flights)
    "passive+steered-t0": [
        {"kind": "passive"},
        {"kind": "laser", "steered": True, "max_duty": LASER_DUTY, "budget_at_start": 1.0},
    ],
}
DEFAULT_SUITES = ("ideal", "passive", "passive+fixed", "passive+steered", "passive+steered-first")
# The wire scenes: wire heights above the ground (m), radii (m), seeds
WIRE_HEIGHTS_M = (8.0, 15.0)
WIRE_RADII_M = (0.01, 0.02)
WIRE_SEEDS = (0, 1)
WIRE_AT_N_M = 150.0  # the wire crosses the route (north) here, east -25 .. 25 m
WIRE_HALF_SPAN_M = 25.0
WIRE_POLE_CLEAR_M = 3.0  # cells this near a pole are the pole's, not the wire's
WIRE_DETECT_BAND_M = 1.5  # a cell within this below the wire's height holds the wire
T_95 = 1.96  # normal quantile; the t quantile for n >= 30 differs by < 3 %


def with_suite(scenario, suite: str, source: str):
    data = scenario_to_dict(scenario)
    if SUITES[suite] is not None:
        data["sensor"] = [dict(s) for s in SUITES[suite]]
    return scenario_from_dict(data, source)


def battery(stride: int, hills: int) -> list[Scene]:
    out: list[Scene] = []
    for name, gen in FAMILIES.items():
        scenes = gen(seeds=range(1, hills + 1)) if name == "hills" else gen(seed=0)
        out += scenes if name == "hills" else scenes[::stride]
    return out


def spec_scenes(path: str, seeds: int, law: str | None) -> list[Scene]:
    """A campaign spec's flights (its first ``seeds`` seeds per case) as battery scenes."""
    spec = load_spec(path)
    out: list[Scene] = []
    for case in spec.cases():
        values = dict(case.values)
        if law is not None and values.get("guidance.law", law) != law:
            continue
        base = int(load_scenario(case.source, case.overrides).seed)
        for i in range(seeds):
            sc = load_scenario(case.source, case.overrides, seed=base + i)
            label = " ".join(f"{k}={v}" for k, v in case.values if k != "guidance.law")
            name = " ".join(filter(None, (spec.name, label, f"seed{base + i}")))
            out.append(Scene(name, spec.name, sc, float(sc.flight.speed_kt)))
    return out


def wire_scene(height_m: float, radius_m: float, seed: int) -> dict:
    n = WIRE_AT_N_M
    return {
        "name": f"wire-{height_m:g}m-r{radius_m * 100:g}cm-s{seed}",
        "seed": seed,
        "flight": {"max_time_s": 120.0, "heading_deg": 0.0},
        "route": {"waypoints": [[0.0, 0.0], [300.0, 0.0]]},
        "pole": [
            {"at": [n, -WIRE_HALF_SPAN_M], "height_m": height_m + 0.5},
            {"at": [n, WIRE_HALF_SPAN_M], "height_m": height_m + 0.5},
        ],
        "wire": [
            {
                "from": [n, -WIRE_HALF_SPAN_M],
                "to": [n, WIRE_HALF_SPAN_M],
                "height_m": height_m,
                "radius_m": radius_m,
            }
        ],
    }


def fly_row(job: tuple) -> dict:
    """One flight: (kind, suite, name, family, scenario dict); kind "battery" or "wire"."""
    kind, suite, name, family, data = job
    sc = with_suite(scenario_from_dict(data, f"<{name}>"), suite, f"<{name}:{suite}>")
    t0 = time.perf_counter()
    setup = prepare(sc, sensor_threads=1)
    detect_m = math.nan
    cycles = flight_cycles(setup)
    wire = sc.wire[0] if (kind == "wire" and sc.wire) else None
    if wire is not None:
        db = setup.database
        e_span = np.arange(-WIRE_HALF_SPAN_M + WIRE_POLE_CLEAR_M, WIRE_HALF_SPAN_M - 1e-9, 0.5)
        n_span = np.full_like(e_span, WIRE_AT_N_M)
        ground = setup.world.ground_height(n_span, e_span)
        h_wire = ground + wire.height_m
    try:
        while True:
            tick = next(cycles)
            if wire is not None and math.isnan(detect_m):
                i, j, inside = db.cell_index(n_span, e_span)
                ii, jj = i[inside], j[inside]
                hit = db.seen[ii, jj] & (db.heights[ii, jj] >= h_wire[inside] - WIRE_DETECT_BAND_M)
                if hit.any():
                    detect_m = WIRE_AT_N_M - float(tick.x[0])
    except StopIteration as end:
        result = end.value
    s = result.summary
    return {
        "kind": kind,
        "suite": suite,
        "name": name,
        "family": family,
        "outcome": s["outcome"],
        "collided": bool(s["collided"]),
        "near_misses": int(s.get("near_misses", 0)),
        "min_clearance_m": float(s["min_clearance_m"]),
        "contour_frac": float(s.get("contour_frac", 0.0)),
        "mean_agl_m": float(s.get("mean_agl_m", math.nan)),
        "gates": list(s.get("gates_crossed", [])),
        "distance_m": float(s["distance_m"]),
        "route_length_m": float(s["route_length_m"]),
        "progress_m": float(s["progress_m"]),
        "flight_time_s": float(s["flight_time_s"]),
        "emission_frac": float(s.get("emission_frac", 0.0)),
        "wire_detect_m": detect_m,
        "wall_s": time.perf_counter() - t0,
    }


def mean_ci(values) -> tuple[float, float, float]:
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m = float(v.mean())
    h = T_95 * float(v.std(ddof=1)) / math.sqrt(v.size) if v.size > 1 else math.nan
    return m, m - h, m + h


def _pct(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:5.1f} [{100 * lo:4.1f}, {100 * hi:5.1f}]" if n else "-"


def table(rows: list[dict]) -> list[str]:
    lines = [
        "| suite | flights | reached % [95 %] | collided % [95 %] | near-miss flights % [95 %] "
        "| path / nominal [95 %] | emission frac [95 %] | min clearance median / 5 % (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for suite in SUITES:
        rs = [r for r in rows if r["suite"] == suite and r["kind"] == "battery"]
        n = len(rs)
        if not n:
            continue
        reached = sum(r["outcome"] == "reached" for r in rs)
        coll = sum(r["collided"] for r in rs)
        near = sum(r["near_misses"] > 0 for r in rs)
        ratio = mean_ci(r["distance_m"] / r["progress_m"] for r in rs if r["outcome"] == "reached")
        em = mean_ci(r["emission_frac"] for r in rs)
        clr = np.asarray([r.get("min_clearance_m", math.nan) for r in rs], dtype=float)
        clr = clr[np.isfinite(clr)]
        clr_text = f"{np.median(clr):.2f} / {np.percentile(clr, 5):.2f}" if clr.size else "-"
        lines.append(
            f"| {suite} | {n} | {_pct(reached, n)} | {_pct(coll, n)} | {_pct(near, n)} "
            f"| {ratio[0]:.3f} [{ratio[1]:.3f}, {ratio[2]:.3f}] "
            f"| {em[0]:.3f} [{em[1]:.3f}, {em[2]:.3f}] | {clr_text} |"
        )
    return lines


def family_table(rows: list[dict]) -> list[str]:
    fams = list(dict.fromkeys(r["family"] for r in rows if r["kind"] == "battery"))
    lines = ["| suite | " + " | ".join(f"{f} reached / coll" for f in fams) + " |"]
    lines.append("| --- |" + " --- |" * len(fams))
    for suite in SUITES:
        cells = []
        for f in fams:
            rs = [r for r in rows if r["suite"] == suite and r["family"] == f]
            if r_n := len(rs):
                ok = sum(r["outcome"] == "reached" for r in rs)
                cells.append(f"{ok}/{r_n} / {sum(r['collided'] for r in rs)}")
            else:
                cells.append("-")
        lines.append(f"| {suite} | " + " | ".join(cells) + " |")
    return lines


def behaviour_table(rows: list[dict]) -> list[str]:
    """Per suite and family: contour fraction and mean height above ground (means), and the
    rate of each gate crossed (the behaviours of Figs. 7-9, Wilson intervals)."""
    battery_rows = [r for r in rows if r["kind"] == "battery"]
    fams = list(dict.fromkeys(r["family"] for r in battery_rows))
    gates = list(dict.fromkeys(g for r in battery_rows for g in r.get("gates", [])))
    lines = ["| suite | family | contour frac | mean AGL (m) | " + " | ".join(gates) + " |"]
    lines.append("| --- | --- | --- | --- |" + " --- |" * len(gates))
    for suite in SUITES:
        for f in fams:
            rs = [r for r in battery_rows if r["suite"] == suite and r["family"] == f]
            if not rs:
                continue
            n = len(rs)
            cf = mean_ci(r.get("contour_frac", math.nan) for r in rs)[0]
            agl = mean_ci(r.get("mean_agl_m", math.nan) for r in rs)[0]
            cells = [_pct(sum(g in r.get("gates", []) for r in rs), n) for g in gates]
            lines.append(f"| {suite} | {f} | {cf:.3f} | {agl:.1f} | " + " | ".join(cells) + " |")
    return lines


def wire_table(rows: list[dict]) -> list[str]:
    names = list(dict.fromkeys(r["name"] for r in rows if r["kind"] == "wire"))
    if not names:
        return []
    lines = ["| suite | " + " | ".join(names) + " | outcomes |"]
    lines.append("| --- |" + " --- |" * (len(names) + 1))
    for suite in SUITES:
        cells, outs = [], []
        for nm in names:
            r = next((r for r in rows if r["suite"] == suite and r["name"] == nm), None)
            if r is None:
                cells.append("-")
                continue
            d = r["wire_detect_m"]
            cells.append("never" if math.isnan(d) else f"{d:.0f} m")
            outs.append("C" if r["collided"] else r["outcome"][0])
        lines.append(f"| {suite} | " + " | ".join(cells) + f" | {''.join(outs)} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stride", type=int, default=4, help="every N-th scene of each family")
    ap.add_argument("--hills", type=int, default=2, help="hills seeds 1..N")
    ap.add_argument("--suites", nargs="*", default=list(DEFAULT_SUITES), choices=list(SUITES))
    ap.add_argument("--no-wires", action="store_true")
    ap.add_argument(
        "--spec",
        action="append",
        default=[],
        help="fly this campaign spec's scenes instead of the battery (repeatable)",
    )
    ap.add_argument("--seeds", type=int, default=20, help="with --spec: seeds per case")
    ap.add_argument(
        "--law",
        default="paper",
        help="with --spec: only the cases of this guidance.law ('all': every case)",
    )
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", help="write every flight's row to this JSON file")
    args = ap.parse_args(argv)
    law = None if args.law == "all" else args.law
    if args.spec:
        scenes = [sc for p in args.spec for sc in spec_scenes(p, args.seeds, law)]
    else:
        scenes = battery(args.stride, args.hills)
    jobs = []
    for suite in args.suites:
        for scene in scenes:
            jobs.append(("battery", suite, scene.name, scene.family,
                         scenario_to_dict(scene.scenario)))  # fmt: skip
        if not args.no_wires:
            for h in WIRE_HEIGHTS_M:
                for rad in WIRE_RADII_M:
                    for seed in WIRE_SEEDS:
                        w = wire_scene(h, rad, seed)
                        jobs.append(("wire", suite, w["name"], "wire", w))
    t0 = time.perf_counter()
    rows = []
    with Pool(args.workers) as pool:
        for k, row in enumerate(pool.imap(fly_row, jobs), 1):
            rows.append(row)
            print(f"[{k}/{len(jobs)} {time.perf_counter() - t0:6.0f} s] {row['suite']:<16} "
                  f"{row['name']:<40} {row['outcome']:<8} near {row['near_misses']} "
                  f"emit {row['emission_frac']:.3f} wire {row['wire_detect_m']:.0f}",
                  file=sys.stderr, flush=True)  # fmt: skip
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)
    print("\n".join(table(rows)))
    print()
    print("\n".join(family_table(rows)))
    print()
    print("\n".join(behaviour_table(rows)))
    print()
    print("Wire: distance of first detection (along the route), outcomes r/t/C per scene")
    print("\n".join(wire_table(rows)))
    print(f"\n{len(rows)} flights in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
