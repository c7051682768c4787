#!/usr/bin/env python
"""Fly the safety battery (noeflight.scenario.families) and print a table per family.

    .venv/bin/python scripts/safety_battery.py                  # every family
    .venv/bin/python scripts/safety_battery.py walls streets    # some families
    .venv/bin/python scripts/safety_battery.py --match toward   # scenes whose name has it
    .venv/bin/python scripts/safety_battery.py --out rows.parquet --set guidance.law=vfh
    .venv/bin/python scripts/safety_battery.py hills --hills density_per_ha=2   # sparser woods

One flight at a time on one sensor thread (the machine is shared). Per family: scenes,
collisions, near misses (episodes under 1.5 m clearance), reached rate with its 95 % Wilson
interval, the min-clearance distribution (min / 10th percentile / median), the contour
fraction and the mean height above ground; then every collision with its scene and time.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from noeflight.campaign.stats import wilson_interval
from noeflight.scenario.families import FAMILIES, Scene, all_families, family
from noeflight.scenario.load import scenario_from_dict, scenario_to_dict
from noeflight.sim.battery import NEAR_MISS_M, ROW_COLUMNS, fly_scene

_HILLS_KEYS = ("density_per_ha", "amplitude_m", "wavelength_m", "route_m", "speed_kt",
               "clearance_ft")  # fmt: skip


def _with_overrides(scene: Scene, overrides: list[str]) -> Scene:
    if not overrides:
        return scene
    sc = scenario_from_dict(scenario_to_dict(scene.scenario), f"<{scene.name}>", None, overrides)
    return Scene(scene.name, scene.family, sc, scene.start_speed_kt, scene.params)


def family_table(rows: list[dict]) -> list[str]:
    lines = [
        f"{'family':<8} {'scenes':>6} {'coll':>4} {'near':>4} {'reached':>7} "
        f"{'95% Wilson':>13} {'clr min':>7} {'p10':>6} {'median':>6} {'contour':>7} "
        f"{'AGL m':>6} {'time s':>6}"
    ]
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam]
        n = len(rs)
        reached = sum(r["outcome"] == "reached" for r in rs)
        lo, hi = wilson_interval(reached, n)
        clr = np.array([r["min_clearance_m"] for r in rs], dtype=float)
        clr = clr[np.isfinite(clr)]

        def p(q: float, clr=clr) -> float:
            return float(np.percentile(clr, q)) if clr.size else math.nan

        ncoll = sum(r["collided"] for r in rs)
        near = sum(r["near_misses"] for r in rs)
        cmin = float(np.min(clr)) if clr.size else math.nan
        contour = float(np.mean([r["contour_frac"] for r in rs]))
        agl = float(np.mean([r["mean_agl_m"] for r in rs]))
        ft = float(np.mean([r["flight_time_s"] for r in rs]))
        wil = f"[{lo:.2f}, {hi:.2f}]"
        lines.append(
            f"{fam:<8} {n:>6} {ncoll:>4} {near:>4} {reached / n:>7.2f} {wil:>13} "
            f"{cmin:>7.2f} {p(10):>6.2f} {p(50):>6.2f} {contour:>7.2f} {agl:>6.2f} {ft:>6.1f}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "families", nargs="*", help=f"families to fly (default all): {', '.join(FAMILIES)}"
    )
    ap.add_argument("--seed", type=int, default=0, help="the battery's seed (default 0)")
    ap.add_argument("--match", default="", help="only scenes whose name contains this")
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a scenario override applied to every scene (repeatable)",
    )
    ap.add_argument(
        "--hills",
        dest="hills_kw",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a keyword of the hills scenes (repeatable): density_per_ha, amplitude_m, "
        "wavelength_m, route_m, speed_kt, clearance_ft",
    )
    ap.add_argument("--out", help="write every row to this parquet file")
    ap.add_argument("--quiet", action="store_true", help="no line per flight")
    args = ap.parse_args(argv)
    hills_kw = {}
    for item in args.hills_kw:
        key, sep, value = item.partition("=")
        if not sep or key not in _HILLS_KEYS:
            print(f"--hills {item!r}: expected KEY=VALUE, KEY one of {', '.join(_HILLS_KEYS)}",
                  file=sys.stderr)  # fmt: skip
            return 2
        try:
            hills_kw[key] = float(value)
        except ValueError:
            print(f"--hills {item!r}: {value!r} is not a number", file=sys.stderr)
            return 2

    if args.families:
        scenes = []
        for name in args.families:
            scenes += (
                family(name, seeds=range(args.seed + 1, args.seed + 7), **hills_kw)
                if name == "hills"
                else family(name, seed=args.seed)
            )
    elif hills_kw:
        print("--hills needs the hills family named", file=sys.stderr)
        return 2
    else:
        scenes = all_families(args.seed)
    scenes = [_with_overrides(s, args.overrides) for s in scenes if args.match in s.name]
    if not scenes:
        print("no scene matches", file=sys.stderr)
        return 2
    rows = []
    t0 = time.perf_counter()
    for i, scene in enumerate(scenes, 1):
        row = fly_scene(scene, sensor_threads=1)
        rows.append(row)
        if not args.quiet:
            print(
                f"[{i:3d}/{len(scenes)}] {row['name']:<34} {row['outcome']:<8} "
                f"t {row['flight_time_s']:6.1f} s  clr {row['min_clearance_m']:6.2f} m  "
                f"near {row['near_misses']}  contour {row['contour_frac']:.2f}  "
                f"agl {row['mean_agl_m']:5.1f}  hover-turns {row['hover_turns']}",
                flush=True,
            )
    wall = time.perf_counter() - t0
    print()
    print(
        f"near miss: an episode of clearance under {NEAR_MISS_M} m; "
        f"{len(rows)} flights in {wall:.0f} s wall"
    )
    print("\n".join(family_table(rows)))
    coll = [r for r in rows if r["collided"]]
    if coll:
        print("\ncollisions:")
        for r in coll:
            print(f"  {r['name']:<34} t = {r['collision_t_s']:6.2f} s   {r['message']}")
    other = [r for r in rows if r["outcome"] not in ("reached", "collided")]
    if other:
        print("\nneither reached nor collided:")
        for r in other:
            print(f"  {r['name']:<34} {r['outcome']:<8} t = {r['flight_time_s']:6.1f} s")
    if args.out:
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({c: [r[c] for r in rows] for c in ROW_COLUMNS}), args.out)
        print(f"\nrows written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
