"""Compiled inner loops of the guidance cycle: same results bit for bit.

Each kernel is the scalar form of a numpy expression or Python loop elsewhere in the guidance,
with the same floating-point operations in the same order, so its result is identical to it:
- ``corridor_clear`` / ``corridor_free_length``: path_selection.corridor_is_clear (with
  ``_exit_ranges``) and path_selection.corridor_free_length. Elementwise arithmetic only; the
  reductions are ``all`` (a boolean) and ``min`` (order-free without NaN: obstacle bins have a
  finite range, and the caller's ``max(0.0, ...)`` turns a zero of either sign into +0.0).
- ``turning_candidates``: the loops of path_selection.turning_candidates (asin, cos, sin and
  wrap_pi as there).
- ``footprint_heights``: altitude_profile.footprint_heights. Its max over a footprint is
  order-free except for the sign of a zero maximum reached by both +0.0 and -0.0; such rows
  are flagged, and the caller then keeps numpy's result (see there).

The trigonometric functions are the C library's in all three (numpy's float64 sin/cos on this
machine, CPython's math module, numba's math): ``benchmarks/bench_guidance.py`` checks every
kernel against the numpy/Python code it replaces (kept as ``_*_numpy`` functions) on random
maps and paths before it times anything, and stops with an error if one differs.

Measured per call on a fig6 flight (``benchmarks/bench_guidance.py`` prints the parts).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit

_TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True)
def _wrap_pi(a):
    # frames.wrap_pi; numba's float % is CPython's (fmod, then the divisor's sign).
    return (a + math.pi) % _TWO_PI - math.pi


@njit(cache=True, nogil=True)
def _pass_offset(r_m, half_width_m):
    # path_selection._pass_offset: asin(min(1, w / r)), a right angle for r <= 0 (or NaN).
    if r_m > 0.0:
        x = half_width_m / r_m
        return math.asin(x if x < 1.0 else 1.0)  # Python's min(1.0, x)
    return 0.5 * math.pi


@njit(cache=True, nogil=True)
def corridor_clear(
    bearing, rng, max_range, path_bearing, length, half_width, half_width_sq, ahead_cos
):
    """True when every obstacle bin (range < max_range) is at or beyond its exit range.

    ``half_width_sq`` is the caller's ``half_width ** 2`` (CPython's pow, as in numpy's
    expression, where the Python float is squared before the array operation)."""
    for k in range(rng.shape[0]):
        r = rng[k]
        if not r < max_range:
            continue
        delta = bearing[k] - path_bearing
        c = math.cos(delta)
        if not c > ahead_cos:
            c = 0.0
        s = abs(math.sin(delta))
        if c > 0.0:
            side = half_width / s if s > 0.0 else np.inf
            front = length / c
            rect = side if side < front else front  # np.minimum (no NaN here)
            ls = length * s
            disc = half_width_sq - ls * ls
            if disc >= 0.0:
                cap = length * c + math.sqrt(disc if disc > 0.0 else 0.0)
            else:
                cap = 0.0
            t_exit = rect if rect > cap else cap  # np.maximum (no NaN here)
        else:
            t_exit = 0.0
        if not r >= t_exit:
            return False
    return True


class FreeLength(NamedTuple):
    """What ``corridor_free_length`` returns."""

    found: bool  # some bin is in the corridor ahead
    length_m: float  # the minimum of along - sqrt(w^2 - cross^2) over those bins (inf if none)


@njit(cache=True, nogil=True)
def corridor_free_length(
    bearing, rng, max_range, path_bearing, half_width, half_width_sq, ahead_cos
):
    """Minimum over the hit bins of along - sqrt(w^2 - cross^2) (``FreeLength``)."""
    found = False
    best = np.inf
    for k in range(rng.shape[0]):
        r = rng[k]
        if not r < max_range:
            continue  # no obstacle (or NaN): never a hit, its trigonometry is not needed
        delta = bearing[k] - path_bearing
        along = r * math.cos(delta)
        cross = r * abs(math.sin(delta))
        if along > ahead_cos * r and cross < half_width:
            x = along - math.sqrt(half_width_sq - cross * cross)
            if not found or x < best:
                best = x
            found = True
    return FreeLength(found, best)


@njit(cache=True, nogil=True)
def turning_candidates(
    rng,
    bearing,
    max_range,
    step,
    full,
    jump,
    pn,
    pe,
    ref_bearing,
    half_width,
    max_dev,
    use_heading,
    heading,
    envelope,
    extend,
    out,
):
    """The candidates of path_selection.turning_candidates in its order (openings on the left
    first, then on the right, each by increasing bin). ``out`` (2n, 8): bearing, length,
    end n, end e, edge n, edge e, deviation, side (0 left, 1 right). Returns the count."""
    n = rng.shape[0]
    half = 0.5 * step
    quarter = 0.5 * math.pi
    count = 0
    for pass_ in range(2):
        sign = -1.0 if pass_ == 0 else 1.0
        inward = 1 if sign < 0.0 else -1
        for k in range(n):
            rk = rng[k]
            # The neighbour on the opening's side: the previous bin for sign -1, the next for
            # sign +1 (np.roll on a full circle, -inf beyond a partial sector's ends).
            kn = k - 1 if sign < 0.0 else k + 1
            # ``jump[kn]``: the rise onto that neighbour that makes an opening.
            if full:
                if kn < 0:
                    kn += n
                elif kn >= n:
                    kn -= n
                r_nb = rng[kn]
                thr = jump[kn]
            elif 0 <= kn < n:
                r_nb = rng[kn]
                thr = jump[kn]
            else:
                r_nb = -np.inf
                thr = 0.0
            if not r_nb - rk >= thr:
                continue
            edge_bearing = bearing[k] + sign * half
            b = edge_bearing + sign * _pass_offset(rk, half_width)
            j = k
            for _ in range(n - 1):
                j_next = j + inward
                if full:
                    if j_next < 0:
                        j_next += n
                    elif j_next >= n:
                        j_next -= n
                elif not 0 <= j_next < n:
                    break
                rj = rng[j_next]
                if rj >= max_range or rj - rng[j] >= jump[j_next]:
                    break
                a_j = bearing[j_next] + sign * half
                if abs(_wrap_pi(a_j - edge_bearing)) > quarter:
                    break
                b_j = a_j + sign * _pass_offset(rj, half_width)
                if sign * _wrap_pi(b_j - b) > 0.0:
                    b = b_j
                j = j_next
            b = _wrap_pi(b)
            dev = _wrap_pi(b - ref_bearing)
            if abs(dev) > max_dev:
                continue
            if use_heading and abs(_wrap_pi(b - heading)) > envelope:
                continue
            abeam = rk * math.cos(_wrap_pi(edge_bearing - b))
            length = (0.0 if 0.0 > abeam else abeam) + extend  # Python's max(abeam, 0.0)
            out[count, 0] = b
            out[count, 1] = length
            out[count, 2] = pn + length * math.cos(b)
            out[count, 3] = pe + length * math.sin(b)
            out[count, 4] = pn + rk * math.cos(edge_bearing)
            out[count, 5] = pe + rk * math.sin(edge_bearing)
            out[count, 6] = dev
            out[count, 7] = 0.0 if dev < 0.0 else 1.0
            count += 1
    return count


@njit(cache=True, nogil=True)
def footprint_heights(heights, n0, e0, cell, pts, radius, out):
    """altitude_profile.footprint_heights into ``out`` (K,). Returns True when some row's
    maximum is a zero reached by both +0.0 and -0.0 (its sign then depends on the order)."""
    ni, nj = heights.shape
    m = int(math.ceil(radius / cell)) + 1
    half_cell = 0.5 * cell
    r2 = radius * radius
    ambiguous = False
    for q in range(pts.shape[0]):
        pn = pts[q, 0]
        pe = pts[q, 1]
        iq = int(math.floor((pn - n0) / cell))
        jq = int(math.floor((pe - e0) / cell))
        best = -np.inf
        has_nan = False
        pos_zero = False
        neg_zero = False
        for a in range(-m, m + 1):
            ii = iq + a
            cn = n0 + (ii + 0.5) * cell
            dn = abs(pn - cn) - half_cell
            if dn < 0.0:  # np.maximum(x, 0.0) (the sign of a zero is squared away)
                dn = 0.0
            ic = min(max(ii, 0), ni - 1)
            for b in range(-m, m + 1):
                jj = jq + b
                ce = e0 + (jj + 0.5) * cell
                de = abs(pe - ce) - half_cell
                if de < 0.0:
                    de = 0.0
                if not dn * dn + de * de <= r2:
                    continue
                h = float(heights[ic, min(max(jj, 0), nj - 1)])
                if h != h:
                    has_nan = True
                    continue
                if h == 0.0:
                    if math.copysign(1.0, h) > 0.0:
                        pos_zero = True
                    else:
                        neg_zero = True
                if h > best:
                    best = h
        if has_nan:
            out[q] = np.nan
        else:
            out[q] = best
            if best == 0.0 and pos_zero and neg_zero:
                ambiguous = True
    return ambiguous
