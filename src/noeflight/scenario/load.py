"""Loading scenarios (files, built-ins, ``--set`` overrides) and writing them back as TOML.

Every problem found is reported at once, in one ``ScenarioError`` whose lines read
``FILE: LOCATION: message``. LOCATION names the key as ``tree[3].height_m``: arrays of tables
(``[[tree]]``) and arrays are indexed from 0, in the order they appear in the file. A problem
in a value given with ``--set KEY=VALUE`` is located as ``--set KEY``; with ``--seed`` as
``--seed``; a TOML syntax error as ``line L, column C``.
"""

from __future__ import annotations

import copy
import difflib
import os
import re
import tomllib
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import BaseModel, ValidationError

from noeflight.scenario.builtin import BUILTIN_SUFFIX, builtin_names, builtin_path
from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.schema import (
    CROWN_BASE_FRACTION,
    DERIVED_FRACTIONS,
    EAVE_FRACTION,
    REGION_KINDS,
    TERRAIN_KINDS,
    Scenario,
)

Loc = tuple[str | int, ...]
Override = str | tuple[str, Any]  # "KEY=VALUE" (VALUE is TOML) or (KEY, value already parsed)

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_KEY_RE = re.compile(rf"^{_NAME}(\[\d+\])*(\.{_NAME}(\[\d+\])*)*$")
_SEGMENT_RE = re.compile(rf"({_NAME})|\[(\d+)\]")
_TOML_POS_RE = re.compile(r"^(.*) \((at line (\d+), column (\d+)|at end of document)\)$", re.S)
_SHOW_MAX = 40  # characters of an offending value quoted in an error line


# ---------------------------------------------------------------------------------------------
# Locations
# ---------------------------------------------------------------------------------------------
def format_loc(loc: Iterable[str | int]) -> str:
    """``("tree", 3, "height_m")`` -> ``"tree[3].height_m"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def parse_key(key: str) -> Loc:
    """``"region[0].density_per_ha"`` -> ``("region", 0, "density_per_ha")``."""
    if not _KEY_RE.match(key):
        raise ValueError(f"not a key: {key!r} (expected e.g. flight.speed_kt or region[0].count)")
    return tuple(
        m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _SEGMENT_RE.finditer(key)
    )


def _strip_tags(loc: Loc) -> tuple[Loc, str | None]:
    """Drop the discriminated union's tag pydantic puts in a location; return it too."""
    if len(loc) >= 2 and loc[0] == "terrain" and loc[1] in TERRAIN_KINDS:
        return loc[:1] + loc[2:], str(loc[1])
    if len(loc) >= 3 and loc[0] == "region" and isinstance(loc[1], int) and loc[2] in REGION_KINDS:
        return loc[:2] + loc[3:], str(loc[2])
    return loc, None


# ---------------------------------------------------------------------------------------------
# The schema's shape, for key look-ups (overrides, suggestions)
# ---------------------------------------------------------------------------------------------
def _alternatives(tp: Any) -> list[Any]:
    """The types a value of annotation ``tp`` may take (Annotated and unions unwrapped)."""
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _alternatives(typing.get_args(tp)[0])
    if origin in (typing.Union, types.UnionType):
        return [alt for arg in typing.get_args(tp) for alt in _alternatives(arg)]
    return [] if tp is type(None) else [tp]


def _models(tps: list[Any]) -> list[type[BaseModel]]:
    return [t for t in tps if isinstance(t, type) and issubclass(t, BaseModel)]


def _fields(model: type[BaseModel]) -> dict[str, Any]:
    return {(f.alias or name): f.annotation for name, f in model.model_fields.items()}


def _kind_of(model: type[BaseModel]) -> str | None:
    field = model.model_fields.get("kind")
    if field is None:
        return None
    args = typing.get_args(field.annotation)
    return str(args[0]) if args else None


def schema_problem(loc: Loc) -> str | None:
    """Why ``loc`` names no key of the schema (None when it does). Kinds are merged, so a key
    of any terrain or region kind passes here; validation then refuses it for the wrong kind."""
    current: list[Any] = [Scenario]
    for i, part in enumerate(loc):
        where = format_loc(loc[:i]) or "the top level"
        if Any in current:  # a free table ([guidance.params]): its law's Params checks it
            return None
        if isinstance(part, int):
            elements = [
                typing.get_args(t)[0]
                for t in current
                if typing.get_origin(t) in (tuple, list) and typing.get_args(t)
            ]
            if not elements:
                return f"{where} is not an array"
            current = [a for e in elements for a in _alternatives(e)]
            continue
        models = _models(current)
        if not models:
            return f"{where} is not a table"
        keys: dict[str, list[Any]] = {}
        for model in models:
            for key, tp in _fields(model).items():
                keys.setdefault(key, []).extend(_alternatives(tp))
        if part not in keys:
            return f"unknown key{_suggest(str(part), list(keys))}"
        current = keys[part]
    return None


def _suggest(word: str, candidates: list[str]) -> str:
    close = difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _extra_key_message(loc: Loc, tag: str | None) -> str:
    """The message for an unknown key at ``loc`` (its table found by walking the schema)."""
    parent, key = loc[:-1], str(loc[-1])
    current: list[Any] = [Scenario]
    for part in parent:
        if isinstance(part, int):
            current = [
                a
                for t in current
                if typing.get_origin(t) in (tuple, list)
                for a in _alternatives(typing.get_args(t)[0])
            ]
        else:
            current = [
                a for m in _models(current) for a in _alternatives(_fields(m).get(part, None))
            ]
    models = _models(current)
    if tag is not None:
        own = [m for m in models if _kind_of(m) == tag]
        others = [m for m in models if _kind_of(m) != tag and key in _fields(m)]
        if others:
            kinds = " or ".join(repr(_kind_of(m)) for m in others)
            return f"not a key of kind = {tag!r} (only of kind = {kinds})"
        models = own
    valid = [k for m in models for k in _fields(m)]
    return f"unknown key{_suggest(key, valid)}"


# ---------------------------------------------------------------------------------------------
# Error lines
# ---------------------------------------------------------------------------------------------
def _show(value: Any) -> str:
    """A short TOML-like rendering of an offending value."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = '"' + value + '"'
    elif isinstance(value, dict):
        text = "a table"
    else:
        text = repr(value).replace("(", "[").replace(")", "]")
    return text if len(text) <= _SHOW_MAX else text[: _SHOW_MAX - 3] + "..."


_TYPE_WORDS = {
    "float_type": "a number",
    "int_type": "an integer",
    "string_type": "a string",
    "bool_type": "true or false",
    "tuple_type": "an array",
    "list_type": "an array",
    "dict_type": "a table",
    "model_type": "a table",
    "model_attributes_type": "a table",
}


def _message(err: dict[str, Any], loc: Loc, tag: str | None) -> tuple[Loc, str]:
    """(location, message) for one pydantic error, in the file's words."""
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind == "extra_forbidden":
        return loc, _extra_key_message(loc, tag)
    if kind == "missing":
        if loc and isinstance(loc[-1], int):
            return loc[:-1], "too few values in this array"
        return loc, "missing (this key is required)"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        expected = ctx.get("expected_tags") or ", ".join(
            repr(k) for k in (TERRAIN_KINDS if loc[:1] == ("terrain",) else REGION_KINDS)
        )
        if kind == "union_tag_not_found":
            return (*loc, "kind"), f"missing (one of {expected})"
        got = value.get("kind") if isinstance(value, dict) else value
        return (*loc, "kind"), f"must be one of {expected} (got {_show(got)})"
    if kind in _TYPE_WORDS:
        return loc, f"must be {_TYPE_WORDS[kind]} (got {_show(value)})"
    if kind in ("too_short", "too_long"):
        bound = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        word = "at least" if kind == "too_short" else "at most"
        return loc, f"needs {word} {bound} entries (got {ctx.get('actual_length')})"
    if kind == "string_too_short" and ctx.get("min_length") == 1:
        return loc, "must not be empty"
    if kind in ("scenario_value", "range_order"):
        return loc, err["msg"]
    text = err["msg"].removeprefix("Value error, ").replace("Input should be", "must be")
    if not isinstance(value, dict | list | tuple):
        text += f" (got {_show(value)})"
    return loc, text


def _problem_lines(exc: ValidationError, source: str, overridden: dict[str, str]) -> list[str]:
    lines = []
    errors = exc.errors()
    inner = {tuple(e["loc"][:k]) for e in errors for k in range(1, len(e["loc"]))}
    for err in errors:
        # pydantic counts only the valid elements of an array: a bad waypoint of two also
        # reads "too few values"; the element's own problem is the one to say
        if err["type"] == "too_short" and tuple(err["loc"]) in inner:
            continue
        loc, tag = _strip_tags(tuple(err["loc"]))
        loc, message = _message(err, loc, tag)
        lines.append(f"{source}: {_locate(format_loc(loc), overridden)}: {message}")
    return lines


def _locate(where: str, overridden: dict[str, str]) -> str:
    """Name the command-line option when the value came from one (the last one that set it)."""
    for key, option in reversed(overridden.items()):
        if where == key:
            return option
        if where.startswith((key + ".", key + "[")):
            return f"{option} (at {where})"
    return where or "the top level"


# ---------------------------------------------------------------------------------------------
# Overrides
# ---------------------------------------------------------------------------------------------
def toml_loads(text: str) -> dict[str, Any]:
    """``tomllib.loads`` with every way it can fail as a ``tomllib.TOMLDecodeError``.

    tomllib raises ``ValueError`` for an integer of more than ``sys.get_int_max_str_digits()``
    digits (4300) and ``RecursionError`` for arrays or inline tables nested some hundreds
    deep; both are bad input, not bugs."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raise
    except RecursionError:
        raise tomllib.TOMLDecodeError("arrays or tables nested too deeply") from None
    except ValueError as exc:
        why = "an integer with too many digits" if "digits" in str(exc) else str(exc)
        raise tomllib.TOMLDecodeError(why) from None


def parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML value (``20``, ``[1, 2]``, ``"x"``, ``true``), else the bare
    text as a string (``hills``). A value TOML cannot hold (too many digits, nested too deep)
    raises ``ValueError``."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ValueError("the value's arrays or tables are nested too deeply") from None
    except ValueError as exc:
        raise ValueError(
            "an integer with too many digits" if "digits" in str(exc) else str(exc)
        ) from None


def parse_override(item: Override) -> tuple[str, Any]:
    """``"flight.speed_kt=20"`` -> ``("flight.speed_kt", 20)``; a pair passes through."""
    if isinstance(item, tuple):
        return item
    key, sep, value = item.partition("=")
    if not sep:
        raise ValueError("expected KEY=VALUE, e.g. flight.speed_kt=20")
    return key.strip(), parse_value(value.strip())


def apply_overrides(
    raw: dict[str, Any], overrides: Iterable[Override]
) -> tuple[list[tuple[str, str]], dict[str, str]]:
    """Set each override in ``raw`` (in place). Returns (problems as (location, message),
    {normalised key: "--set KEY"} for the keys that were set)."""
    problems: list[tuple[str, str]] = []
    applied: dict[str, str] = {}
    for item in overrides:
        key_text = item.partition("=")[0].strip() if isinstance(item, str) else item[0]
        label = f"--set {_show(key_text)[1:-1] if len(key_text) > _SHOW_MAX else key_text}"
        try:
            key, value = parse_override(item)
            label = f"--set {key}"
            loc = parse_key(key)
        except ValueError as exc:
            problems.append((label, str(exc)))
            continue
        why = schema_problem(loc)
        if why is None:
            why = _assign(raw, loc, value)
        if why is not None:
            problems.append((label, why))
            continue
        applied.pop(format_loc(loc), None)
        applied[format_loc(loc)] = label
    return problems, applied


def _assign(raw: dict[str, Any], loc: Loc, value: Any) -> str | None:
    node: Any = raw
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        where = format_loc(loc[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                return f"{format_loc(loc[:i])} is not an array in the scenario"
            if part >= len(node):
                return f"no {where}: the scenario has {len(node)} (indexed from 0)"
        elif not isinstance(node, dict):
            return f"{format_loc(loc[:i])} is not a table in the scenario"
        if last:
            node[part] = value
            return None
        nxt = loc[i + 1]
        if isinstance(part, str) and part not in node:
            if isinstance(nxt, int):
                return f"no {where}{[nxt]}: the scenario has none (indexed from 0)"
            node[part] = {}
        node = node[part]
    return None


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------
def resolve(name_or_path: str | os.PathLike[str]) -> tuple[Path, str]:
    """(file, the name error lines give it) for a built-in name or a scenario file path.

    A string with a path separator or the ``.toml`` suffix is a path; otherwise a built-in
    name, or a file of that name when there is no such built-in."""
    text = os.fspath(name_or_path)
    looks_like_path = (
        not isinstance(name_or_path, str)
        or "/" in text
        or os.sep in text
        or text.endswith(BUILTIN_SUFFIX)
    )
    if not looks_like_path and text in builtin_names():
        return builtin_path(text), f"{text}{BUILTIN_SUFFIX}"
    path = Path(text)
    if not path.is_file():
        hint = "" if looks_like_path else f" (built-ins: {', '.join(builtin_names())})"
        what = "not a file" if path.exists() else "no such file or built-in scenario"
        raise ScenarioError([f"{text}: {what}{hint}"])
    return path, text


def load_scenario(
    name_or_path: str | os.PathLike[str],
    overrides: Iterable[Override] = (),
    seed: int | None = None,
) -> Scenario:
    """The validated scenario of a built-in name or a file, with ``--set`` overrides applied
    (``"flight.speed_kt=20"`` or ``("flight.speed_kt", 20)``) and, when given, its seed
    replaced. Raises one ``ScenarioError`` with every problem."""
    path, source = resolve(name_or_path)
    try:
        # utf-8-sig: a byte-order mark (some editors write one) is not part of the TOML text
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise ScenarioError([f"{source}: cannot read: {exc.strerror or exc}"]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError([f"{source}: not UTF-8 text (byte {exc.start})"]) from None
    return loads_scenario(text, source, path.parent, overrides, seed)


def loads_scenario(
    text: str,
    source: str = "<string>",
    base_dir: str | os.PathLike[str] | None = None,
    overrides: Iterable[Override] = (),
    seed: int | None = None,
) -> Scenario:
    """Like ``load_scenario`` for TOML text; relative paths in it are taken from ``base_dir``
    (default: the working directory)."""
    text = text.removeprefix("\ufeff")
    try:
        raw = toml_loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = _TOML_POS_RE.match(str(exc))
        if match and match.group(3):
            where, what = f"line {match.group(3)}, column {match.group(4)}", match.group(1)
        elif match:
            where, what = "end of file", match.group(1)
        else:
            where, what = "TOML", str(exc)
        raise ScenarioError([f"{source}: {where}: invalid TOML: {what}"]) from None
    return scenario_from_dict(raw, source, base_dir, overrides, seed)


def scenario_from_dict(
    raw: dict[str, Any],
    source: str = "<dict>",
    base_dir: str | os.PathLike[str] | None = None,
    overrides: Iterable[Override] = (),
    seed: int | None = None,
) -> Scenario:
    """Validate a scenario given as the dict a TOML file parses to (it is not modified)."""
    raw = copy.deepcopy(raw)
    problems, overridden = apply_overrides(raw, overrides)
    lines = [f"{source}: {where}: {message}" for where, message in problems]
    if seed is not None:
        raw["seed"] = seed
        overridden["seed"] = "--seed"
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    try:
        scenario = Scenario.model_validate(raw, context={"base_dir": base})
    except ValidationError as exc:
        lines += _problem_lines(exc, source, overridden)
        raise ScenarioError(lines) from None
    if lines:
        raise ScenarioError(lines)
    scenario._source = source
    return scenario


# ---------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------
_DUMP_HEADER = (
    "# noeflight scenario {name!r}: every key, with the defaults made explicit\n"
    "# (a tree's crown_base_m and a house's eave_height_m only where they differ from\n"
    f"# {CROWN_BASE_FRACTION:g} and {EAVE_FRACTION:g} x height_m; see docs/scenarios.md). "
    "Edit and fly with `noe fly FILE`.\n"
)


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario as a TOML-ready dict: every key with its value (defaults made explicit;
    optional keys that are unset, and empty lists of objects, left out). ``kind`` comes first
    in a table."""
    data = scenario.model_dump(mode="python", by_alias=True, exclude_none=True)

    def kind_first(node: Any) -> Any:
        if isinstance(node, dict):
            keys = sorted(node, key=lambda k: k != "kind")  # stable: the rest keep their order
            return {k: kind_first(node[k]) for k in keys}
        if isinstance(node, list | tuple):
            return [kind_first(v) for v in node]
        return node

    return {
        k: kind_first(v) for k, v in data.items() if not (isinstance(v, tuple | list) and not v)
    }


# Derived defaults of objects: (array, key, fraction of height_m). A value that follows its rule
# is left to it in the dump (it loads back the same float), so `noe scenarios show` prints no
# 0.3 x 12 = 3.5999999999999996; a value given otherwise is written.
_DERIVED = tuple((array, key, fraction) for (array, key), fraction in DERIVED_FRACTIONS.items())


def _without_derived(data: dict[str, Any]) -> dict[str, Any]:
    for array, key, fraction in _DERIVED:
        for item in data.get(array, ()):
            if key in item and item[key] == fraction * item["height_m"]:
                del item[key]
    return data


def _is_flat_array(value: Any) -> bool:
    """An array of numbers, simple strings or such arrays: written on one line."""
    if not isinstance(value, list | tuple) or not value:
        return False
    return all(
        (isinstance(v, int | float) and not isinstance(v, bool))
        or (isinstance(v, str) and re.fullmatch(r"[A-Za-z0-9_.-]*", v) is not None)
        or _is_flat_array(v)
        for v in value
    )


def _inline(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_inline(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'  # only [A-Za-z0-9_.-]: nothing to escape
    return repr(value)  # a finite int or float (the schema refuses NaN and infinities)


def _key_value(key: str, value: Any) -> str:
    if _is_flat_array(value):
        return f"{key} = {_inline(value)}"
    return tomli_w.dumps({key: value}).rstrip("\n")


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as TOML with every default explicit; it loads back equal.

    Tables and arrays of tables are written in the schema's order, each value through
    tomli-w (numeric arrays such as points and ranges on one line)."""
    data = _without_derived(scenario_to_dict(scenario))
    lines = [_DUMP_HEADER.format(name=scenario.name)]
    sections: list[tuple[str, dict[str, Any]]] = []
    for key, value in data.items():
        if isinstance(value, dict):
            sections.append((f"[{key}]", value))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            sections.extend((f"[[{key}]]", item) for item in value)
        else:
            lines.append(_key_value(key, value))
    for header, table in sections:
        if any(isinstance(v, dict) for v in table.values()):
            return _DUMP_HEADER.format(name=scenario.name) + "\n" + tomli_w.dumps(data)
        lines += ["", header] + [_key_value(k, v) for k, v in table.items()]
    return "\n".join(lines) + "\n"
