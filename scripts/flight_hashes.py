"""Fingerprints of the built-in flights, to show a restructuring changed no flight.

    .venv/bin/python scripts/flight_hashes.py [--out FILE] [--compare FILE] [NAME ...]

Flies each named scenario (default: demo, fig6-fig9 with the generic plant, fig7 with
JSBSim, fig7 and fig8 with the VFH+ baseline, fig7 contour-only) through ``noeflight.sim.loop.fly``
and hashes every log column, the events and the summary (less its wall-clock timing). With
``--compare FILE`` it exits 1 naming each flight whose fingerprint differs from FILE's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly

# name -> (scenario, overrides)
FLIGHTS = {
    "demo": ("demo", ()),
    "fig6": ("fig6", ()),
    "fig7": ("fig7", ()),
    "fig8": ("fig8", ()),
    "fig9": ("fig9", ()),
    "fig7_jsbsim": ("fig7", ("vehicle.model=jsbsim",)),
    "fig7_vfh": ("fig7", ("guidance.law=vfh",)),
    "fig8_vfh": ("fig8", ("guidance.law=vfh",)),
    "fig7_contour": ("fig7", ("guidance.law=contour-only",)),
}
# summary keys that measure the machine, not the flight
WALL_KEYS = ("wall_time_s", "timing", "realtime_factor", "timing_s")


def fingerprint(result) -> dict[str, str]:
    log = hashlib.sha256()
    for name in result.log.column_names:
        col = result.log.column(name)
        log.update(name.encode())
        values = col.to_numpy()
        if np.issubdtype(values.dtype, np.number):
            log.update(np.ascontiguousarray(values).tobytes())
        else:  # the mode column: its text
            log.update("|".join(map(str, values)).encode())
    events = hashlib.sha256(
        json.dumps([e.to_dict() for e in result.events], sort_keys=True).encode()
    )
    summary = {k: v for k, v in result.summary.items() if k not in WALL_KEYS}
    summ = hashlib.sha256(json.dumps(summary, sort_keys=True, default=str).encode())
    return {
        "log": log.hexdigest()[:16],
        "events": events.hexdigest()[:16],
        "summary": summ.hexdigest()[:16],
        "rows": str(result.log.num_rows),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(FLIGHTS))
    ap.add_argument("--out", help="write the fingerprints to this JSON file")
    ap.add_argument("--compare", help="JSON file of earlier fingerprints to compare with")
    args = ap.parse_args(argv)
    prints = {}
    for name in args.names:
        scen, overrides = FLIGHTS[name]
        result = fly(load_scenario(scen, overrides=list(overrides)))
        prints[name] = fingerprint(result)
        print(name, json.dumps(prints[name]), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(prints, f, indent=1, sort_keys=True)
    if args.compare:
        with open(args.compare) as f:
            old = json.load(f)
        bad = [n for n in prints if n in old and old[n] != prints[n]]
        for n in bad:
            diff = [k for k in prints[n] if prints[n][k] != old[n].get(k)]
            print(f"DIFFERS: {n} ({', '.join(diff)})")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
