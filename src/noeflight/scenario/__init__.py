"""Scenario files (docs/spec/scenario.md): the schema, loading with overrides, built-ins."""

from noeflight.scenario.builtin import builtin_descriptions, builtin_names, builtin_path
from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.load import (
    dump_scenario,
    load_scenario,
    loads_scenario,
    parse_override,
    scenario_from_dict,
    scenario_to_dict,
)
from noeflight.scenario.schema import Scenario

__all__ = [
    "Scenario",
    "ScenarioError",
    "builtin_descriptions",
    "builtin_names",
    "builtin_path",
    "dump_scenario",
    "load_scenario",
    "loads_scenario",
    "parse_override",
    "scenario_from_dict",
    "scenario_to_dict",
]
