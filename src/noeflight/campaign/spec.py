"""The campaign spec (docs/spec/cli.md, "Campaigns"): what to fly, how often, what varies.

```toml
base = "fig6"                 # a built-in name, or a scenario file (relative to the spec)
flights_per_case = 20         # seeds: the base scenario's seed + 0, 1, ... N-1
[sweep]                       # keys in the --set syntax, each a list of values;
"flight.speed_kt" = [10, 15, 20]          # the cases are their product
```
or ``files = ["a.toml", "b.toml"]`` instead of ``base``: the files are one more swept
dimension (column ``file``), crossed with the sweep.

Validation follows the scenario files' rule: everything that is wrong is reported at once,
one line per problem naming the spec file and the key, as a ``ScenarioError``.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from noeflight.scenario.errors import ScenarioError

# A key in the --set syntax: dotted names, each optionally indexed, e.g. region[0].count.
_SET_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$")
_KNOWN_KEYS = ("name", "description", "base", "files", "flights_per_case", "sweep", "set")
DEFAULT_FLIGHTS_PER_CASE = 1  # a spec without flights_per_case flies each case once
# Bounds, checked before anything is planned: a campaign is flown on a few machines
# in hours to days (a flight takes seconds to a minute), and its plan and rows live in memory.
MAX_FLIGHTS_PER_CASE = 10_000
MAX_FLIGHTS = 100_000  # cases x flights_per_case
FILE_KEY = "file"  # the column (and case value) that names the scenario file of a files spec


def format_override(key: str, value: object) -> str:
    """``KEY=VALUE`` exactly as a user would write it after ``--set``.

    The value in TOML spelling, which ``--set`` parses first (scenario/load.py,
    ``parse_value``); strings are quoted (``guidance.law="paper"``) so that a string such as
    ``"10"`` stays a string.
    """
    if isinstance(value, list | tuple):
        inner = (format_override("", v)[1:] for v in value)
        return f"{key}=[{', '.join(inner)}]"
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, int):
        text = str(value)
    elif isinstance(value, float):
        text = repr(value)
    else:
        text = json.dumps(str(value))  # a JSON string is a valid TOML basic string
    return f"{key}={text}"


@dataclass(frozen=True)
class Case:
    """One combination of the swept values (and, for ``files``, one scenario file).

    ``source``: a built-in scenario name or an absolute scenario file path, as
    ``load_scenario`` takes it. ``values``: the swept key -> value of this case, in the
    spec's key order (``file`` first for a ``files`` spec, as the path written in the spec).
    """

    index: int
    source: str
    values: tuple[tuple[str, object], ...]
    fixed: tuple[tuple[str, object], ...] = ()  # the spec's [set]: every case, before the sweep

    @property
    def overrides(self) -> tuple[str, ...]:
        fixed = tuple(format_override(k, v) for k, v in self.fixed)
        return fixed + tuple(format_override(k, v) for k, v in self.values if k != FILE_KEY)

    @property
    def label(self) -> str:
        """A short human name, e.g. ``flight.speed_kt=10 guidance.law=paper``."""
        if not self.values:
            return self.source
        return " ".join(f"{k}={v}" for k, v in self.values)


@dataclass(frozen=True)
class CampaignSpec:
    path: Path
    name: str
    description: str
    sources: tuple[str, ...]  # resolved (built-in names, or absolute file paths)
    source_labels: tuple[str, ...]  # as written in the spec
    uses_files: bool
    flights_per_case: int
    sweep: tuple[tuple[str, tuple[object, ...]], ...]
    fixed: tuple[tuple[str, object], ...] = ()  # [set]: KEY = value for every case

    @property
    def swept_keys(self) -> tuple[str, ...]:
        keys = tuple(k for k, _ in self.sweep)
        return ((FILE_KEY,) + keys) if self.uses_files else keys

    def cases(self) -> list[Case]:
        """The product of the sweep (files outermost, then the keys in the spec's order)."""
        out: list[Case] = []
        lists = [vals for _, vals in self.sweep]
        keys = [k for k, _ in self.sweep]
        for src, label in zip(self.sources, self.source_labels, strict=True):
            for combo in itertools.product(*lists):
                values = tuple(zip(keys, combo, strict=True))
                if self.uses_files:
                    values = ((FILE_KEY, label),) + values
                out.append(Case(len(out), src, values, self.fixed))
        return out


def _is_builtin_name(text: str) -> bool:
    """A built-in scenario is named by a bare word; anything with a suffix or a / is a file."""
    return "/" not in text and "\\" not in text and not text.endswith(".toml")


def _resolve_source(text: str, spec_dir: Path, where: str, problems: list[str]) -> str:
    if _is_builtin_name(text):
        return text
    p = Path(text)
    if not p.is_absolute():
        p = spec_dir / p
    if not p.is_file():
        problems.append(f"{where}: scenario file not found: {p}")
    return str(p.resolve())


def _key_problem(key: str, verb: str) -> str:
    """Why ``key`` cannot be swept or set in a spec ("" when it can)."""
    if not _SET_KEY.match(key):
        return "not a key in the --set syntax (like region[0].count)"
    if key == FILE_KEY or key in ("seed", "name"):
        return f"cannot be {verb} (seeds come from flights_per_case)"
    return ""


def _scalar_ok(v: object) -> bool:
    if isinstance(v, bool | int | str):
        return True
    return isinstance(v, float) and math.isfinite(v)


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign spec. Raises ``ScenarioError`` listing every problem."""
    path = Path(path)
    fname = path.name
    from noeflight.scenario.load import toml_loads

    try:
        raw = toml_loads(path.read_bytes().decode("utf-8-sig"))
    except FileNotFoundError:
        raise ScenarioError([f"{fname}: campaign spec not found: {path}"]) from None
    except IsADirectoryError:
        raise ScenarioError([f"{path}: not a file (a campaign spec is a TOML file)"]) from None
    except OSError as exc:
        raise ScenarioError([f"{path}: cannot read: {exc.strerror or exc}"]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError([f"{fname}: not UTF-8 text (byte {exc.start})"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"{fname}: not valid TOML: {exc}"]) from None
    return parse_spec(raw, path)


def parse_spec(raw: dict, path: Path) -> CampaignSpec:
    """Validate a spec already parsed from TOML (``path`` names it and anchors relative files)."""
    fname = path.name
    spec_dir = path.resolve().parent
    problems: list[str] = []
    for key in raw:
        if key not in _KNOWN_KEYS:
            known = ", ".join(_KNOWN_KEYS)
            problems.append(f"{fname}: {key}: unknown key (expected one of {known})")

    name = raw.get("name", path.stem)
    if not isinstance(name, str):
        problems.append(f"{fname}: name: must be a string")
        name = path.stem
    description = raw.get("description", "")
    if not isinstance(description, str):
        problems.append(f"{fname}: description: must be a string")
        description = ""

    sources: list[str] = []
    labels: list[str] = []
    uses_files = "files" in raw
    if ("base" in raw) == uses_files:
        problems.append(f"{fname}: base: give exactly one of base (a scenario) or files (a list)")
    elif uses_files:
        files = raw["files"]
        if not isinstance(files, list) or not files:
            problems.append(f"{fname}: files: must be a non-empty list of scenario files")
        else:
            for i, f in enumerate(files):
                if not isinstance(f, str) or not f:
                    problems.append(f"{fname}: files[{i}]: must be a file name (a string)")
                    continue
                if f in labels:
                    problems.append(f"{fname}: files[{i}]: {f!r} is listed twice")
                    continue
                sources.append(_resolve_source(f, spec_dir, f"{fname}: files[{i}]", problems))
                labels.append(f)
    else:
        base = raw["base"]
        if not isinstance(base, str) or not base:
            problems.append(f"{fname}: base: must be a built-in scenario name or a file name")
        else:
            sources.append(_resolve_source(base, spec_dir, f"{fname}: base", problems))
            labels.append(base)

    n = raw.get("flights_per_case", DEFAULT_FLIGHTS_PER_CASE)
    if isinstance(n, bool) or not isinstance(n, int):
        problems.append(f"{fname}: flights_per_case: must be an integer")
        n = DEFAULT_FLIGHTS_PER_CASE
    elif n < 1:
        problems.append(f"{fname}: flights_per_case: must be at least 1")
    elif n > MAX_FLIGHTS_PER_CASE:
        problems.append(
            f"{fname}: flights_per_case: {n} is more than the {MAX_FLIGHTS_PER_CASE} allowed"
        )
        n = DEFAULT_FLIGHTS_PER_CASE

    sweep: list[tuple[str, tuple[object, ...]]] = []
    raw_sweep = raw.get("sweep", {})
    if not isinstance(raw_sweep, dict):
        problems.append(f"{fname}: sweep: must be a table of KEY = [values]")
        raw_sweep = {}
    for key, vals in raw_sweep.items():
        where = f"{fname}: sweep.{json.dumps(key)}"
        why = _key_problem(key, "swept")
        if why:
            problems.append(f"{where}: {why}")
            continue
        if not isinstance(vals, list) or not vals:
            problems.append(f"{where}: must be a non-empty list of values")
            continue
        bad = [i for i, v in enumerate(vals) if not _scalar_ok(v)]
        for i in bad:
            problems.append(f"{where}[{i}]: must be a number, a string or a boolean")
        if bad:
            continue
        seen: list[object] = []
        for i, v in enumerate(vals):
            if any(type(v) is type(s) and v == s for s in seen):
                problems.append(f"{where}[{i}]: {v!r} is listed twice")
            seen.append(v)
        sweep.append((key, tuple(vals)))

    fixed: list[tuple[str, object]] = []
    raw_set = raw.get("set", {})
    if not isinstance(raw_set, dict):
        problems.append(f"{fname}: set: must be a table of KEY = value")
        raw_set = {}
    for key, val in raw_set.items():
        where = f"{fname}: set.{json.dumps(key)}"
        why = _key_problem(key, "set here")
        if why:
            problems.append(f"{where}: {why}")
        elif key in raw_sweep:
            problems.append(f"{where}: is swept too; give it in one place")
        elif not (_scalar_ok(val) or (isinstance(val, list) and val and all(map(_scalar_ok, val)))):
            problems.append(f"{where}: must be a number, a string, a boolean or a list of them")
        else:
            fixed.append((key, val))

    n_cases = max(1, len(sources)) * math.prod(len(v) for _, v in sweep)
    if not problems and n_cases * n > MAX_FLIGHTS:
        sizes = " x ".join(str(len(v)) for _, v in sweep) or "1"
        problems.append(
            f"{fname}: sweep: {n_cases} cases ({sizes} values"
            + (f" x {len(sources)} files" if uses_files else "")
            + f") x {n} flights_per_case = {n_cases * n} flights, more than the "
            f"{MAX_FLIGHTS} a campaign may plan"
        )
    if problems:
        raise ScenarioError(problems)
    return CampaignSpec(
        path=path.resolve(),
        name=name,
        description=description,
        sources=tuple(sources),
        source_labels=tuple(labels),
        uses_files=uses_files,
        flights_per_case=n,
        sweep=tuple(sweep),
        fixed=tuple(fixed),
    )
