"""Fuzz the inputs of ``noe check``, ``noe fly`` and ``noe campaign``.

A seeded mutator over the built-in scenarios and the example campaign specs: each mutation
replaces one value with an extreme or a wrong-typed one (in the file or through ``--set``),
or damages the file's text (a byte-order mark, deep nesting, a 5000-digit integer, bytes that
are not UTF-8, a cut). Every run must end with exit status 0 (accepted) or 2 (refused, one
line per problem, no traceback) within its time budget. The figures printed per command:
files tried, refused, accepted, tracebacks (exit 1 or a traceback printed), crashes (killed by
a signal, e.g. a segmentation fault), hangs (the time budget ran out).

    .venv/bin/python scripts/fuzz_inputs.py                       # the long run (~30 min)
    .venv/bin/python scripts/fuzz_inputs.py --checks 40 --flights 4 --campaigns 4 --seed 1
    .venv/bin/python scripts/fuzz_inputs.py --show                # print every bad case

Each run is a subprocess (a segfault must not take the fuzzer down) with its address space
limited to ``--memory-gib`` so that an allocation a value implies cannot exhaust the machine.
``tests/test_fuzz_inputs.py`` runs a few examples of each kind as part of the test suite.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import random
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

import tomli_w

ROOT = Path(__file__).resolve().parent.parent
BUILTIN_DIR = ROOT / "src" / "noeflight" / "scenario" / "builtin"
SPEC_DIR = ROOT / "examples" / "campaigns"
BIG_INT = "9" * 5000  # more digits than Python converts to int by default (4300)
_BIG = "__BIG_INT__"

# Values tried in place of a key's value: extremes of every kind, wrong types.
EXTREMES: tuple[Any, ...] = (
    0,
    -1,
    0.001,
    5e-324,
    1e-6,
    1e5,
    1e12,
    1e308,
    -1e308,
    10_000,
    500,
    1000,
    _BIG,
    "",
    "x",
    "../../escape",
    True,
    [],
    [1e308, 1e308],
    [-1e7, 1e7],
    {"a": 1},
)

OUTCOMES = ("accepted", "refused", "traceback", "crash", "hang")

# Keys of the tables every scenario has (given or by default), tried as often as the file's
# own leaves: these reach the sensor, the guidance, the autopilot and the loop.
TABLE_KEYS = (
    "seed",
    "flight.speed_kt",
    "flight.clearance_ft",
    "flight.heading_deg",
    "flight.max_time_s",
    "flight.start",
    "route.goal_radius_m",
    "route.waypoints",
    "sim.base_rate_hz",
    "sim.log_rate_hz",
    "terrain.prior_posting_m",
    "terrain.elevation_m",
    "sensor.pixels",
    "sensor.fov_deg",
    "sensor.rate_hz",
    "sensor.max_range_m",
    "sensor.noise_m",
    "sensor.look_down_deg",
    "sensor.mount_forward_m",
    "guidance.rate_hz",
    "guidance.reference_lookahead_s",
    "guidance.range_map_sector_deg",
    "guidance.range_map_step_deg",
    "guidance.range_map_max_m",
    "guidance.obstacle_rise_m",
    "guidance.safety_margin_m",
    "guidance.max_deviation_deg",
    "guidance.search_envelope_deg",
    "guidance.max_hover_turns",
    "guidance.turning_point_jump_m",
    "guidance.profile_lookahead_s",
    "guidance.max_climb_rate_mps",
    "guidance.stop_decel_mps2",
    "guidance.gamma_window_s",
    "autopilot.tau_v_s",
    "autopilot.k_r",
    "autopilot.a_max_mps2",
    "autopilot.phi_max_deg",
    "autopilot.slow_rate_hz",
    "autopilot.fast_rate_hz",
    "autopilot.lag_speedup",
    "autopilot.attitude_ref_omega_rad_s",
    "autopilot.hover_turn_rate_deg_s",
)


@dataclasses.dataclass
class Case:
    kind: str  # check | fly | campaign
    what: str  # a short description of the mutation
    text: bytes  # the file's content
    args: list[str]  # extra command-line arguments
    suffix: str = ".toml"


@dataclasses.dataclass
class Outcome:
    case: Case
    outcome: str
    rc: int | None
    seconds: float
    stderr: str


def _leaves(node: Any, path: tuple = ()) -> list[tuple]:
    """Every path to a scalar or a small array in a parsed TOML document."""
    out: list[tuple] = []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _leaves(v, (*path, k))
    elif isinstance(node, list) and node and all(isinstance(v, dict) for v in node):
        for i, v in enumerate(node):
            out += _leaves(v, (*path, i))
    else:
        out.append(path)
        if isinstance(node, list):
            out += [(*path, i) for i, v in enumerate(node) if not isinstance(v, list | dict)]
    return out


_MISSING = object()


def _get_in(doc: Any, path: tuple) -> Any:
    node = doc
    for p in path:
        try:
            node = node[p]
        except (KeyError, IndexError, TypeError):
            return _MISSING
    return node


def _set_in(doc: Any, path: tuple, value: Any) -> None:
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _dumps(doc: dict) -> bytes:
    text = tomli_w.dumps(doc)
    return text.replace(f'"{_BIG}"', BIG_INT).encode()


def _set_key(path: tuple) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _set_value(value: Any) -> str:
    """The value in TOML, on one line (as it is typed after ``--set KEY=``)."""
    if isinstance(value, str):
        return BIG_INT if value == _BIG else f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_set_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_set_value(v)}" for k, v in value.items()) + "}"
    return tomli_w.dumps({"v": value}).removeprefix("v = ").strip()


def _text_damage(rng: random.Random, text: bytes) -> tuple[str, bytes]:
    choice = rng.randrange(6)
    if choice == 0:
        return "utf-8 bom", b"\xef\xbb\xbf" + text
    if choice == 1:
        depth = rng.choice((200, 1000, 5000))
        return f"nesting {depth}", text + b"\nx = " + b"[" * depth + b"]" * depth + b"\n"
    if choice == 2:
        return "5000-digit integer", text.replace(b"seed = ", b"seed = " + BIG_INT.encode(), 1)
    if choice == 3:
        cut = rng.randrange(max(1, len(text)))
        return f"cut at {cut}", text[:cut]
    if choice == 4:
        return "not utf-8", text[:10] + b"\xff\xfe\x80" + text[10:]
    return "inline table nesting", text + b"\nx = " + b"{a = " * 3000 + b"1" + b"}" * 3000 + b"\n"


def mutate_scenario(rng: random.Random, kind: str) -> Case:
    files = sorted(BUILTIN_DIR.glob("*.toml"))
    base = rng.choice(files)
    raw_text = base.read_bytes()
    doc = tomllib.loads(raw_text.decode())
    extra = ["--set", "flight.max_time_s=2"] if kind == "fly" else []
    r = rng.random()
    if r < 0.12:
        what, text = _text_damage(rng, raw_text)
        return Case(kind, f"{base.stem}: {what}", text, extra)
    if rng.random() < 0.5:
        path = tuple(rng.choice(TABLE_KEYS).split("."))
    else:
        path = rng.choice(_leaves(doc))
    value = _BIG if rng.random() < 0.03 else rng.choice([v for v in EXTREMES if v != _BIG])
    if r < 0.35 or _get_in(doc, path) is _MISSING:  # through --set (a key the file lacks)
        arg = f"{_set_key(path)}={_set_value(value)}"
        # the flight's max_time_s comes first so that a --set of it is the one that counts
        return Case(kind, f"{base.stem}: --set {arg[:60]}", raw_text, [*extra, "--set", arg])
    _set_in(doc, path, value)
    shown = _set_value(value)[:40]
    return Case(kind, f"{base.stem}: {_set_key(path)} = {shown}", _dumps(doc), extra)


def mutate_spec(rng: random.Random) -> Case:
    spec = rng.choice(sorted(SPEC_DIR.glob("*.toml")))
    raw_text = spec.read_bytes()
    doc = tomllib.loads(raw_text.decode())
    doc["flights_per_case"] = 1
    doc.setdefault("sweep", {})["flight.max_time_s"] = [1]
    # one case only: the first value of every swept list
    for key, vals in list(doc["sweep"].items()):
        doc["sweep"][key] = vals[:1]
    r = rng.random()
    if r < 0.2:
        what, text = _text_damage(rng, _dumps(doc))
        return Case("campaign", f"{spec.stem}: {what}", text, [])
    choice = rng.randrange(5)
    if choice == 0:
        value = rng.choice((0, -1, 10**9, 10**12, _BIG, 1.5, "4"))
        doc["flights_per_case"] = value
        what = f"flights_per_case = {_set_value(value)[:20]}"
    elif choice == 1:
        n = rng.choice((100, 10_000, 10**8))
        # n cases from a product of a few long lists of valid speeds
        doc["sweep"]["flight.speed_kt"] = [10 + i * 1e-9 for i in range(min(n, 100))]
        doc["sweep"]["flight.clearance_ft"] = [10 + i * 1e-9 for i in range(max(1, n // 100))]
        what = f"{n} cases"
    elif choice == 2:
        value = rng.choice(EXTREMES)
        key = rng.choice(("flight.speed_kt", "sensor.max_range_m", "guidance.law", "seed"))
        doc["sweep"][key] = [value]
        what = f"sweep {key} = [{_set_value(value)[:30]}]"
    elif choice == 3:
        value = rng.choice(("nope", "../x.toml", "/", "", 3, ["fig6"]))
        doc["base"] = value
        what = f"base = {value!r}"
    else:
        key = rng.choice(("bogus", "files", "name"))
        doc[key] = rng.choice((1, [], ["a.toml", "a.toml"], "x" * 300, "../../escape"))
        what = f"{key} = {doc[key]!r}"[:60]
    return Case("campaign", f"{spec.stem}: {what}", _dumps(doc), [])


def _limit_memory(gib: float) -> Any:
    def apply() -> None:
        limit = int(gib * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return apply


def run_case(case: Case, workdir: Path, timeout_s: float, memory_gib: float) -> Outcome:
    noe = str(Path(sys.executable).with_name("noe"))
    src = workdir / f"input{case.suffix}"
    src.write_bytes(case.text)
    out = workdir / "out"
    if case.kind == "check":
        cmd = [noe, "check", str(src), *case.args]
    elif case.kind == "fly":
        cmd = [noe, "fly", str(src), "--quiet", "--out", str(out), *case.args]
    else:
        cmd = [noe, "campaign", str(src), "--out", str(out), "--workers", "1", *case.args]
    env = {**os.environ, "PYTHONFAULTHANDLER": ""}
    env.pop("PYTHONFAULTHANDLER")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd,
            cwd=workdir,
            capture_output=True,
            timeout=timeout_s,
            preexec_fn=_limit_memory(memory_gib),
            env=env,
        )
    except subprocess.TimeoutExpired as exc:
        err = (exc.stderr or b"").decode(errors="replace")
        return Outcome(case, "hang", None, time.perf_counter() - t0, err)
    seconds = time.perf_counter() - t0
    err = proc.stderr.decode(errors="replace")
    if proc.returncode < 0:
        outcome = "crash"
    elif proc.returncode == 0 and "Traceback" not in err:
        outcome = "accepted"
    elif proc.returncode == 2 and "Traceback" not in err and err.strip():
        outcome = "refused"
    else:
        outcome = "traceback"
    return Outcome(case, outcome, proc.returncode, seconds, err)


def cases(seed: int, checks: int, flights: int, campaigns: int) -> list[Case]:
    rng = random.Random(seed)
    out = [mutate_scenario(rng, "check") for _ in range(checks)]
    out += [mutate_scenario(rng, "fly") for _ in range(flights)]
    out += [mutate_spec(rng) for _ in range(campaigns)]
    return out


def run(
    all_cases: list[Case],
    timeouts: dict[str, float],
    memory_gib: float,
    progress: bool = False,
) -> list[Outcome]:
    results = []
    for i, case in enumerate(all_cases):
        with tempfile.TemporaryDirectory(prefix="noe-fuzz-") as tmp:
            res = run_case(case, Path(tmp), timeouts[case.kind], memory_gib)
        results.append(res)
        if progress:
            print(
                f"[{i + 1}/{len(all_cases)}] {case.kind:8s} {res.outcome:9s} "
                f"{res.seconds:5.1f} s  {case.what}",
                file=sys.stderr,
                flush=True,
            )
    return results


def figures(results: list[Outcome]) -> dict[str, Counter]:
    table: dict[str, Counter] = {}
    for r in results:
        table.setdefault(r.case.kind, Counter())[r.outcome] += 1
    return table


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checks", type=int, default=300)
    ap.add_argument("--flights", type=int, default=40)
    ap.add_argument("--campaigns", type=int, default=40)
    ap.add_argument("--check-timeout", type=float, default=60.0)
    ap.add_argument("--fly-timeout", type=float, default=180.0)
    ap.add_argument("--campaign-timeout", type=float, default=180.0)
    ap.add_argument("--memory-gib", type=float, default=8.0)
    ap.add_argument("--show", action="store_true", help="print each case that is not 0 or 2")
    ap.add_argument("--progress", action="store_true", help="one line per case on stderr")
    args = ap.parse_args(argv)
    timeouts = {
        "check": args.check_timeout,
        "fly": args.fly_timeout,
        "campaign": args.campaign_timeout,
    }
    t0 = time.perf_counter()
    results = run(
        cases(args.seed, args.checks, args.flights, args.campaigns),
        timeouts,
        args.memory_gib,
        progress=args.progress,
    )
    print(f"fuzz_inputs: seed {args.seed}, {time.perf_counter() - t0:.0f} s")
    print(f"{'command':10s} {'tried':>6s} " + " ".join(f"{o:>9s}" for o in OUTCOMES))
    bad = 0
    for kind, counts in figures(results).items():
        row = " ".join(f"{counts[o]:9d}" for o in OUTCOMES)
        print(f"{kind:10s} {sum(counts.values()):6d} {row}")
        bad += counts["traceback"] + counts["crash"] + counts["hang"]
    if args.show:
        for r in results:
            if r.outcome in ("traceback", "crash", "hang"):
                last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
                print(f"- {r.case.kind} {r.outcome} rc={r.rc}: {r.case.what}\n    {last[:200]}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
