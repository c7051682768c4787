"""Every number the docs quote for a named parameter is that parameter's default.

The pages checked are README.md and docs/*.md (not docs/spec/ nor docs/reference/: copies of
contracts, kept exactly). A page names a parameter, and claims its default, in one of these
forms; every such claim is compared with the default where it lives (the parameter dataclass,
or the scenario schema's model):

- **A key in backticks, then its value** in parentheses or after ``=``:
  "`guidance.max_hover_turns` (1)", "`sensor.fov_deg` (60 deg)",
  "`guidance.unknown_blind_m` = 26 m on", "`guidance.contour_latch` (`true`)". The key is a
  scenario key as ``--set`` takes it (``table.key``; the kinds of ``terrain`` and ``region``
  merged), a field of another parameter dataclass by its class (``NoeEnvParams.max_speed_mps``,
  ``OTHER_PARAMS``), or a bare field name: resolved in the tables the section names
  (a heading, or a line starting with "`[[tree]]`") and otherwise among every table and
  dataclass, where it must be unique.
- **A table** with a column headed "default" (or "as built", or starting with "default"),
  a row per key (the key in backticks in the "key" column, or the first); a "kind" column
  picks the kind of a ``[[region]]``. A cell that starts with no value, e.g. "(required)",
  claims nothing.
- **The paper's symbols** (``SYMBOLS``), then ``=`` or a space and a number: "tau_v = 1.5 s",
  "phi_max 30 deg". Inside a formula (``tan(phi_max) = 5.7``) a symbol claims nothing.
- **A setting called the default**: "`sensor.ray_caster = "packet"`, the default", "at the
  default `guidance.rate_hz = 10`".
- **A range**: "`autopilot.phi_max_deg` in (0, 90)" is compared with the schema's range
  (``noeflight.scenario.schema.number_ranges``).

A value that is *not* the default is written as a setting, inside one code span
("`flight.start_speed_kt = 0`", "`--set guidance.max_hover_turns=100`"), or in words ("with
phi_max set to 45 deg"); those claim nothing. A number matches at the precision it is written
("20.6" matches 20.6; "46" does not match 46.3). A default derived from a height (a tree's
``crown_base_m``) is claimed as its fraction ("`0.3 * height_m`").
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import types
import typing
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from noeflight.control.path_feeder import PathFeederParams
from noeflight.export.replay import ExportParams
from noeflight.guidance.vfh import VfhParams
from noeflight.gym.params import NoeEnvParams, RewardWeights
from noeflight.scenario.schema import DERIVED_FRACTIONS, Scenario, number_ranges
from noeflight.viz.params import VizParams

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SOURCES = sorted((ROOT / "src" / "noeflight").rglob("*.py"))

# The paper's symbols, as the docs write them, and the parameter each is.
SYMBOLS = {
    "tau_v": "autopilot.tau_v_s",  # Eq. (3), the horizontal velocity loop
    "k_r": "autopilot.k_r",  # Eq. (4), the altitude loop
    "k_v": "autopilot.k_v",
    "A_min": "autopilot.a_min_mps2",  # Eqs. (6)-(16), the envelope
    "A_max": "autopilot.a_max_mps2",
    "phi_max": "autopilot.phi_max_deg",
    "omega_f": "autopilot.fast_omega_rad_s",  # the fast-time-scale controller
    "zeta_f": "autopilot.fast_zeta",
    "t_r": "guidance.stop_reaction_s",  # the safe speed's stopping model
    "a_dec": "guidance.stop_decel_mps2",
}
# Parameter dataclasses that are no scenario table, named by their class.
OTHER_PARAMS = (NoeEnvParams, RewardWeights, VizParams, ExportParams, PathFeederParams, VfhParams)

NUMBER = r"[-+]?\d+(?:\.\d+)?"
VALUE = rf'`?(?:{NUMBER}|true|false|"[^"`]*"|\[[^\]`]*\])`?'
KEY = r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)?"
# `key` (value   `key` (default value   `key` = value
KEY_CLAIM = re.compile(rf"`({KEY})`\s*(?:\(\s*(?:default:?\s+)?|=\s*)({VALUE})")
SETTING_CLAIM = re.compile(
    rf"`({KEY})\s*=\s*({VALUE})`(?:,? (?:the|by) default|\s*\(the default|\s*\(default\))"
    rf"|\bdefault:? `({KEY})\s*=\s*({VALUE})`"
)
RANGE_CLAIM = re.compile(rf"`({KEY})`\s+in\s+([\[(]\s*{NUMBER}\s*,\s*{NUMBER}\s*[\])])")
SYMBOL_CLAIM = re.compile(
    r"(?<![\w.])(" + "|".join(map(re.escape, SYMBOLS)) + rf")(?:\s*=\s*|\s+)({NUMBER})(?![\w.])"
)
TABLE_NAME = re.compile(r"`\[\[?([a-z_]+)\]\]?`")
DEFAULT_HEADERS = ("default", "as built")


# ---------------------------------------------------------------------------------------------
# Where the defaults live
# ---------------------------------------------------------------------------------------------
def _models(tp: Any) -> list[type[BaseModel]]:
    """The models a scenario field of annotation ``tp`` holds (unions, tuples unwrapped)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Annotated, typing.Union, types.UnionType, tuple):
        return [m for arg in typing.get_args(tp) for m in _models(arg)]
    return [tp] if isinstance(tp, type) and issubclass(tp, BaseModel) else []


def _kind(model: type[BaseModel]) -> str | None:
    field = model.model_fields.get("kind")
    return typing.get_args(field.annotation)[0] if field is not None else None


@dataclasses.dataclass(frozen=True)
class Param:
    key: str  # as the docs should name it: table.key or Class.field
    defaults: tuple[Any, ...]  # one per kind that has it (terrain, region); () when required


MISSING = object()


def _default(info: Any) -> Any:
    if info.default is not PydanticUndefined:
        return info.default
    return MISSING if info.default_factory is None else info.default_factory()


def _params() -> dict[str, dict[str, Param]]:
    """{table or class name: {field (or alias): Param}}; a region's kinds also as region:KIND."""
    tables: dict[str, dict[str, Param]] = {}
    for table, info in Scenario.model_fields.items():
        models = _models(info.annotation)
        if not models:
            continue
        groups = [(table, models)] + [(f"{table}:{_kind(m)}", [m]) for m in models if _kind(m)]
        # the kind a table of kinds has when none is given: that of the scenario's default
        default_kind = getattr(info.default, "kind", None)
        for name, group in groups:
            fields: dict[str, list[Any]] = {}
            for model in group:
                for fname, finfo in model.model_fields.items():
                    value = _default(finfo)
                    if (table, fname) in DERIVED_FRACTIONS:
                        value = DERIVED_FRACTIONS[(table, fname)]
                    elif fname == "kind" and name == table and default_kind is not None:
                        value = default_kind
                    entry = fields.setdefault(finfo.alias or fname, [])
                    if value is not MISSING:
                        entry.append(value)
            tables[name] = {k: Param(f"{table}.{k}", tuple(v)) for k, v in fields.items()}
    for cls in OTHER_PARAMS:
        tables[cls.__name__] = {
            f.name: Param(
                f"{cls.__name__}.{f.name}",
                ()
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
                else (f.default if f.default is not dataclasses.MISSING else f.default_factory(),),
            )
            for f in dataclasses.fields(cls)
        }
    return tables


PARAMS = _params()


def resolve(key: str, context: tuple[str, ...] = ()) -> Param | str | None:
    """The parameter ``key`` names (a str: why it names none although it must); None when it
    is no parameter at all (a log column, a function)."""
    if "." in key:
        table, field = key.split(".", 1)
        if table not in PARAMS:
            return None
        return PARAMS[table].get(field, f"`{key}`: {table} has no field {field!r}")
    for tables in (context, [t for t in PARAMS if ":" not in t]):
        found = [PARAMS[t][key] for t in tables if key in PARAMS.get(t, {})]
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            keys = ", ".join(p.key for p in found)
            return f"`{key}` could be any of {keys}: name it in full"
    return None


# ---------------------------------------------------------------------------------------------
# Comparing a written value with a default
# ---------------------------------------------------------------------------------------------
def _parse(text: str) -> Any:
    text = text.strip("`")
    if text in ("true", "false"):
        return text == "true"
    if text.startswith('"'):
        return text[1:-1]
    if text.startswith("["):
        return [_parse(t.strip()) for t in text[1:-1].split(",")]
    return text  # a number, kept as written (its precision)


def same(written: Any, default: Any) -> bool:
    if isinstance(written, bool) or isinstance(default, bool):
        return isinstance(written, bool) and isinstance(default, bool) and written == default
    if isinstance(written, list):
        return (
            isinstance(default, tuple | list)
            and len(written) == len(default)
            and all(same(w, d) for w, d in zip(written, default, strict=True))
        )
    if isinstance(default, tuple | list):  # one value for a range [h, h] or a list of one
        return bool(default) and all(same(written, d) for d in default)
    if not isinstance(written, str) or default is None:
        return False
    if isinstance(default, str):
        return written == default
    if not re.fullmatch(NUMBER, written):
        return False
    decimals = len(written.partition(".")[2])
    return math.isclose(round(float(default), decimals), float(written), abs_tol=1e-12)


def _claim(param: Param | str | None, written: str) -> str | None:
    """Why the claim that ``param`` defaults to ``written`` is wrong (None: it holds)."""
    if param is None:
        return None
    if isinstance(param, str):
        return param
    value = _parse(written)
    if not param.defaults:
        return f"`{param.key}` has no default, yet the page gives it {written}"
    if all(same(value, d) for d in param.defaults):
        return None
    shown = " / ".join(repr(d) for d in param.defaults)
    return f"`{param.key}` is quoted as {written}, its default is {shown}"


@functools.cache
def _ranges() -> dict[str, str]:
    return number_ranges()


def _range_text(text: str) -> str:
    return re.sub(r"\s+", "", text)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def page_problems(text: str, page: str = "<page>", markdown: bool = True) -> list[str]:
    """Every claim of ``text`` that does not hold, one line each (``page:line: ...``).

    Markdown: a paragraph is read as one text (a claim may wrap onto the next line), tables row
    by row, code blocks not at all. Otherwise (source files) line by line."""
    if not markdown:
        return [p for n, line in enumerate(text.splitlines(), 1) for p in _prose(page, n, line)]
    problems: list[str] = []
    context: tuple[str, ...] = ()
    header: list[str] | None = None
    in_code = False
    block: list[str] = []
    first = 0

    def flush() -> None:
        problems.extend(_prose(page, first, "\n".join(block), context))
        block.clear()

    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            in_code = not in_code
            continue
        if in_code:
            continue
        starts_section = stripped.startswith("#") or TABLE_NAME.match(stripped) is not None
        if not stripped or starts_section or stripped.startswith("|"):
            flush()
        if starts_section:
            context = tuple(TABLE_NAME.findall(stripped))
        if stripped.startswith("|"):
            cells = _cells(stripped)
            if header is None:
                header = [c.lower() for c in cells]
            elif not set("".join(cells)) <= set("-: "):
                problems += _row_problems(f"{page}:{number}", header, cells, context)
            continue
        header = None
        if stripped:
            first = first if block else number
            block.append(line)
        if starts_section:
            flush()
    flush()
    return problems


def _prose(page: str, first: int, text: str, context: tuple[str, ...] = ()) -> list[str]:
    """The failed claims of a paragraph whose first line is line ``first`` of the page."""
    found: list[tuple[int, str | None]] = []
    for m in KEY_CLAIM.finditer(text):
        found.append((m.start(), _claim(resolve(m.group(1), context), m.group(2))))
    for m in SETTING_CLAIM.finditer(text):
        key, value = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
        found.append((m.start(), _claim(resolve(key, context), value)))
    for m in SYMBOL_CLAIM.finditer(text):
        found.append((m.start(), _claim(resolve(SYMBOLS[m.group(1)]), m.group(2))))
    ranges = _ranges()
    for m in RANGE_CLAIM.finditer(text):
        param = resolve(m.group(1), context)
        if isinstance(param, Param) and param.key in ranges:
            written = " ".join(m.group(2).split())
            if _range_text(written) != _range_text(ranges[param.key]):
                why = f"`{param.key}` is said to be in {written}, the schema checks "
                found.append((m.start(), why + ranges[param.key]))
        else:
            found.append((m.start(), _claim(param, "a range")))
    return [
        f"{page}:{first + text.count(chr(10), 0, at)}: {why}"
        for at, why in sorted(found, key=lambda f: f[0])
        if why is not None
    ]


def _row_problems(where: str, header: list[str], cells: list[str], context) -> list[str]:
    column = next(
        (i for i, h in enumerate(header) if h.startswith(DEFAULT_HEADERS[0]) or h == "as built"),
        None,
    )
    if column is None or column >= len(cells) or len(cells) != len(header):
        return []
    key_column = header.index("key") if "key" in header else 0
    key = re.fullmatch(rf"`({KEY})`", cells[key_column])
    value = re.match(VALUE, cells[column].lstrip("+"))
    if key is None or value is None:
        return []
    if "kind" in header and header.index("kind") != key_column and len(context) == 1:
        context = (f"{context[0]}:{cells[header.index('kind')]}",)
    why = _claim(resolve(key.group(1), context), value.group(0))
    return [] if why is None else [f"{where}: {why}"]


# ---------------------------------------------------------------------------------------------
# The pages
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_quoted_default_is_the_default(page):
    assert page_problems(page.read_text(encoding="utf-8"), page.name) == []


def test_source_comments_quote_the_defaults():
    # the same claims in comments and docstrings ("tau_v = 1.5 s" next to a gain it explains)
    problems = [
        line
        for path in SOURCES
        for line in page_problems(path.read_text(encoding="utf-8"), path.name, markdown=False)
    ]
    assert problems == []


def test_the_pages_make_claims():
    # the markup is in use: a page rewritten without it would pass the test above vacuously
    claims = 0
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        claims += sum(len(r.findall(text)) for r in (KEY_CLAIM, SETTING_CLAIM, SYMBOL_CLAIM))
    assert claims >= 75


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_pages_keep_no_change_history_nor_paths_outside_the_repository(page):
    # the commit log keeps the history; the contracts are copied in docs/spec/
    text = page.read_text(encoding="utf-8")
    assert re.findall(r"\(issue \d+|\bissue \d+\)|shared/spec", text, flags=re.I) == []


def test_symbols_and_other_params_name_real_fields():
    for symbol, key in SYMBOLS.items():
        assert isinstance(resolve(key), Param), symbol


# ---------------------------------------------------------------------------------------------
# The checker fails on a wrong number
# ---------------------------------------------------------------------------------------------
REGION_TABLE = "## `[[region]]`\n| kind | key | default |\n| --- | --- | --- |\n"


@pytest.mark.parametrize(
    "text",
    [
        "at most `guidance.max_hover_turns` (100) hover-turns",
        "at most `guidance.max_hover_turns`\n(100) hover-turns",  # a claim wrapped in a paragraph
        "the loop (tau_v = 2.5 s) stops",
        "bank within phi_max 60 deg",
        "`guidance.unknown_blind_m` = 22 m",
        "a sector of `range_map_sector_deg` (200 deg)",
        "`guidance.contour_latch` (`false`)",
        '`guidance.reference_from` ("position")',
        '`sensor.ray_caster = "embreex"`, the default',
        "one cycle at the default `guidance.rate_hz = 20`",
        "`autopilot.phi_max_deg` in (0, 75)",
        "`NoeEnvParams.max_speed_mps` (20.5 m/s)",
        "`guidance.no_such_key` (3 m)",
        "`rate_hz` (10 Hz)",  # sensor's or guidance's: must be named in full
        "`flight.max_time_s` (600 s)",  # no default at all
        "| key | as built |\n| --- | --- |\n| `guidance.max_hover_turns` | `100` |",
        "## `[[tree]]`\n| key | default |\n| --- | --- |\n| `trunk_radius_m` | `0.4` |",
        REGION_TABLE + "| pole | `radius_m` | `0.01` |",
        "`[[house]]`\n| key | default |\n| --- | --- |\n| `eave_height_m` | `0.7 * height_m` |",
    ],
)
def test_a_wrong_number_is_found(text):
    assert len(page_problems(text)) == 1, text


@pytest.mark.parametrize(
    "text",
    [
        "at most `guidance.max_hover_turns` (1) hover-turn",
        "the loop (tau_v = 1.5 s) stops; A_max tan(phi_max) = 7.2 m/s^2",
        "bank within phi_max 30 deg",
        "`guidance.unknown_blind_m` = 26 m",
        "`flight.start_speed_kt = 0` starts from a hover",  # a setting, not the default
        "`guidance.contour_latch` (`true`)",
        '`sensor.ray_caster = "packet"`, the default',
        "one cycle at the default `guidance.rate_hz = 10`",
        "`autopilot.phi_max_deg` in (0, 90)",
        "`NoeEnvParams.max_speed_mps` (20.6 m/s)",
        "`guidance.reference_lookahead_s` (6 s, 46 m at 15 kt)",
        "`database.seen` (a return landed in the cell)",  # no parameter: an attribute
        "## `[[tree]]`\n| key | default |\n| --- | --- |\n| `trunk_radius_m` | `0.3` |",
        REGION_TABLE + "| pole | `radius_m` | `0.15` |",
        "`[[house]]`\n| key | default |\n| --- | --- |\n| `eave_height_m` | `0.6 * height_m` |",
        "```\nphi_max 60 deg in a code block is an example\n```",
    ],
)
def test_a_right_number_passes(text):
    assert page_problems(text) == [], text
