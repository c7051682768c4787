"""Replays of a saved flight folder for rerun (``.rrd``) and Foxglove (``.mcap``): ``noe export``.

The optional extra ``noeflight[export]`` brings the writers (rerun-sdk, pinned: an ``.rrd``
opens in the viewer of the same version; mcap with Foxglove's protobuf schemas).
docs/export.md: what each file holds, which viewer opens it, what was checked.
"""

from __future__ import annotations

from pathlib import Path

from noeflight.export.replay import ExportParams, Replay, load_replay
from noeflight.scenario.errors import ScenarioError

RRD_FILE = "flight.rrd"
MCAP_FILE = "flight.mcap"
EXTRA_HINT = "pip install 'noeflight[export]'"


def _need(module: str, what: str) -> None:
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise ScenarioError([f"{what} needs the Python package {module!r}: {EXTRA_HINT}"])


def export_flight(
    folder: Path,
    *,
    rrd: Path | None = None,
    mcap: Path | None = None,
    sensor: bool = True,
    params: ExportParams | None = None,
) -> Replay:
    """Write the replays asked for (a path each, or None); returns the replay written."""
    if rrd is not None:
        _need("rerun", "--rrd")
    if mcap is not None:
        for module in ("mcap", "mcap_protobuf", "foxglove_schemas_protobuf"):
            _need(module, "--mcap")
    replay = load_replay(Path(folder), params, sensor=sensor)
    if rrd is not None:
        from noeflight.export.rrd import write_rrd

        write_rrd(replay, rrd)
    if mcap is not None:
        from noeflight.export.mcap import write_mcap

        write_mcap(replay, mcap)
    return replay


__all__ = ["MCAP_FILE", "RRD_FILE", "ExportParams", "Replay", "export_flight", "load_replay"]
