"""Per-case statistics of a campaign: outcome rates with Wilson intervals, clearance, AGL.

Rates are over the flights that finished (status ``ok``); failed flights are counted apart.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from noeflight.campaign.rows import STATUS_OK

# Two-sided 95 % standard-normal quantile, Phi^-1(0.975) (scipy.stats.norm.ppf(0.975)).
Z_95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials (E. B. Wilson, JASA 22, 1927).

    centre = (p + z^2/2n) / (1 + z^2/n), half-width = z/(1 + z^2/n) sqrt(p(1-p)/n + z^2/4n^2).
    (nan, nan) when n == 0. Unlike the normal approximation it stays inside [0, 1] and is
    not degenerate at k = 0 or k = n, which small campaigns hit often.
    """
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n))
    # At k = 0 (k = n) the bound is exactly 0 (1): centre and half-width are then equal, but
    # rounding can leave 1e-17 between them, an interval that excludes p (seen: n = 10,
    # k = 10 gave an upper bound of 0.9999999999999999 and a negative error bar).
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return (lo, hi)


@dataclass(frozen=True)
class Rate:
    k: int
    n: int

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else math.nan

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.k, self.n)


@dataclass(frozen=True)
class GateRate:
    """One ``[[gate]]`` over a group: flights that crossed it, and (for a gate with
    ``above_m``) flights that crossed it above that height at least once."""

    gate: str
    crossed: Rate
    above: Rate | None


@dataclass(frozen=True)
class GroupStats:
    """Statistics of a group of flights (one case, or all flights with one swept value)."""

    label: str
    values: tuple[tuple[str, object], ...]
    flights: int  # all rows, failed ones included
    failed: int
    reached: Rate
    collided: Rate
    contour: Rate  # climbed over: at least one `contour` decision in the flight
    min_clearance_min_m: float  # the smallest clearance of any flight
    min_clearance_mean_m: float  # the mean over flights of each flight's smallest clearance
    mean_agl_m: float  # the mean over flights of each flight's mean height above ground
    max_agl_m: float  # the largest height above ground of any flight
    # Deviation from the nominal route: the mean over flights of each flight's largest
    # cross-track distance, and the largest of any flight.
    cross_track_mean_m: float = math.nan
    cross_track_max_m: float = math.nan
    # Flights with at least one near miss (summary near_misses > 0).
    near_miss: Rate = Rate(0, 0)
    # The scenario's gates, in the order first met (summary gates, sim/gates.py).
    gates: tuple[GateRate, ...] = ()


def _gate_list(row: dict) -> list[dict]:
    """A row's ``gates`` (JSON text in the rows' table, a list in a summary)."""
    g = row.get("gates")
    if isinstance(g, str):
        g = json.loads(g)
    return list(g or ())


def gate_rates(ok: list[dict]) -> tuple[GateRate, ...]:
    """Each gate any of the flights crossed (by name, first met first) rated over them all."""
    names: list[str] = []
    above_judged: set[str] = set()
    per_flight = []
    for r in ok:
        crossings = _gate_list(r)
        per_flight.append(crossings)
        for c in crossings:
            if c["gate"] not in names:
                names.append(c["gate"])
            if c.get("above") is not None:
                above_judged.add(c["gate"])
    n = len(ok)
    out = []
    for name in names:
        crossed = sum(1 for cs in per_flight if any(c["gate"] == name for c in cs))
        above = None
        if name in above_judged:
            k = sum(1 for cs in per_flight if any(c["gate"] == name and c["above"] for c in cs))
            above = Rate(k, n)
        out.append(GateRate(name, Rate(crossed, n), above))
    return tuple(out)


def _col(rows: list[dict], name: str) -> np.ndarray:
    return np.array([float(r[name]) if r.get(name) is not None else np.nan for r in rows])


def _nanstat(fn, a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(fn(a)) if a.size else math.nan


def group_stats(label: str, values: tuple, rows: list[dict]) -> GroupStats:
    ok = [r for r in rows if r.get("status") == STATUS_OK]
    n = len(ok)
    reached = sum(1 for r in ok if r.get("outcome") == "reached")
    collided = sum(1 for r in ok if bool(r.get("collided")))
    contour = sum(1 for r in ok if (r.get("counts_contour") or 0) > 0)
    near = sum(1 for r in ok if (r.get("near_misses") or 0) > 0)
    clear = _col(ok, "min_clearance_m")
    return GroupStats(
        label=label,
        values=tuple(values),
        flights=len(rows),
        failed=len(rows) - n,
        reached=Rate(reached, n),
        collided=Rate(collided, n),
        contour=Rate(contour, n),
        min_clearance_min_m=_nanstat(np.min, clear),
        min_clearance_mean_m=_nanstat(np.mean, clear),
        mean_agl_m=_nanstat(np.mean, _col(ok, "mean_agl_m")),
        max_agl_m=_nanstat(np.max, _col(ok, "max_agl_m")),
        cross_track_mean_m=_nanstat(np.mean, _col(ok, "max_cross_track_m")),
        cross_track_max_m=_nanstat(np.max, _col(ok, "max_cross_track_m")),
        near_miss=Rate(near, n),
        gates=gate_rates(ok),
    )


def case_stats(rows: list[dict]) -> list[GroupStats]:
    """One GroupStats per case, in case order. ``values`` are the case's swept values."""
    by_case: dict[int, list[dict]] = {}
    for r in rows:
        by_case.setdefault(int(r["case"]), []).append(r)
    out = []
    for c in sorted(by_case):
        rs = by_case[c]
        out.append(group_stats(str(rs[0]["case_label"]), (("case", c),), rs))
    return out


def marginal_stats(rows: list[dict], key: str) -> list[GroupStats]:
    """Flights grouped by one swept key's value (pooled over the other keys), sorted by value."""
    groups: dict[object, list[dict]] = {}
    for r in rows:
        groups.setdefault(r.get(key), []).append(r)

    def order(v):
        if isinstance(v, int | float) and not isinstance(v, bool):
            return (0, v, "")
        return (1, 0, str(v))

    return [group_stats(f"{key}={v}", ((key, v),), groups[v]) for v in sorted(groups, key=order)]
