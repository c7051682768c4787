#!/usr/bin/env python
"""The sticks of the built-in flights, counted (the stick limit cycle of the avoidance turns).

    .venv/bin/python scripts/stick_activity.py              # demo, fig6 .. fig9
    .venv/bin/python scripts/stick_activity.py fig7 --window 16 26
    .venv/bin/python scripts/stick_activity.py fig7 --set autopilot.lag_speedup=1

Each flight is logged at every base tick (``sim.log_rate_hz`` = the base rate). Per stick:
flips (from one travel limit to the other within 0.5 s), the time at a travel limit (within
2 % of the travel) and the RMS stick rate (travel units per second), over the whole flight
and over ``--window`` when given (``noeflight.sim.metrics.stick_activity``).
"""

from __future__ import annotations

import argparse

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly
from noeflight.sim.metrics import STICK_CHANNELS, sticks_activity
from noeflight.vehicle.params import VEHICLE_MODELS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=["demo", "fig6", "fig7", "fig8", "fig9"])
    ap.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    print(
        f"{'flight':<8} {'span':>11} "
        + " ".join(f"{ch + ' flips/lim s/rate':>22}" for ch in STICK_CHANNELS)
        + "  outcome"
    )
    for name in args.names:
        sc0 = load_scenario(name, args.set)
        sc = load_scenario(name, [*args.set, ("sim.log_rate_hz", sc0.sim.base_rate_hz)])
        vp = VEHICLE_MODELS[sc.vehicle.model]()
        lo, hi = vp.actuator_min, vp.actuator_max
        r = fly(sc, sensor_threads=1)
        spans = [(-float("inf"), float("inf"), "whole")]
        if args.window:
            w0, w1 = args.window
            spans.append((w0, w1, f"{w0:g}-{w1:g} s"))
        for t0, t1, label in spans:
            a = sticks_activity(r.log, lo, hi, t0, t1)
            cells = " ".join(
                f"{a[ch]['flips']:>6d} {a[ch]['at_limit_s']:>6.2f} {a[ch]['rate_rms']:>8.2f}"
                for ch in STICK_CHANNELS
            )
            s = r.summary
            print(
                f"{name:<8} {label:>11} {cells}  {s['outcome']} {s['flight_time_s']:.1f} s, "
                f"min clearance {s['min_clearance_m']:.2f} m, near misses {s['near_misses']}"
            )


if __name__ == "__main__":
    main()
