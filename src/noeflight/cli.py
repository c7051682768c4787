"""The ``noe`` command (docs/spec/cli.md): parses, loads, calls the library; no logic.

Exit status: 0 done; 2 the input was refused (a usage error, or a ``ScenarioError``: one line
per problem on stderr, no traceback); 1 anything else (a bug: the traceback is printed).

Every command gets that handling from ``NoeGroup``: a command added with ``@app.command()``
(or to a sub-app) only has to raise ``ScenarioError`` for input it refuses.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import click
import typer
from typer.core import TyperGroup

from noeflight import __version__

if TYPE_CHECKING:
    from noeflight.scenario.errors import ScenarioError

EXIT_REFUSED = 2  # cli.md: usage or scenario error (click's own usage errors exit 2 too)


def report_refusal(exc: ScenarioError) -> None:
    """Each problem on its own line on stderr (plain text: no markup, `tree[3]` stays)."""
    for line in exc.problems or [str(exc)]:
        click.echo(line, err=True)


class NoeGroup(TyperGroup):
    """Turns a ``ScenarioError`` raised anywhere below into exit status 2 without a traceback.

    Sub-commands of sub-groups run inside the root group's ``invoke``, so handling it here
    covers every command, including those of ``app.add_typer`` groups.
    """

    def invoke(self, ctx: click.Context) -> Any:
        # Imported here, not at the top: importing the scenario package imports the parameter
        # dataclasses' packages (guidance, ...), which `noe --version` and `--help` need not.
        from noeflight.scenario.errors import ScenarioError

        try:
            return super().invoke(ctx)
        except ScenarioError as exc:
            report_refusal(exc)
            ctx.exit(EXIT_REFUSED)


app = typer.Typer(
    name="noe",
    cls=NoeGroup,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
    help="Automatic nap-of-the-earth flight (after Cheng & Lam, NASA Ames): simulate and "
    "evaluate obstacle-avoidance guidance and control.",
)
scenarios_app = typer.Typer(
    invoke_without_command=True, help="List the built-in scenarios, or show one as TOML."
)
app.add_typer(scenarios_app, name="scenarios")

SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override one scenario key, e.g. --set flight.speed_kt=20 or "
        "--set region[0].density_per_ha=30 (VALUE is TOML; a bare word is a string). "
        "Repeatable.",
    ),
]
SeedOption = Annotated[
    int | None, typer.Option("--seed", help="Replace the scenario's seed.", show_default=False)
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"noe (noeflight) {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Automatic nap-of-the-earth flight: simulate and evaluate."""


@scenarios_app.callback()
def scenarios(ctx: typer.Context) -> None:
    """List the built-in scenarios: one line each, name and description."""
    if ctx.invoked_subcommand is not None:
        return
    from noeflight.scenario import builtin_descriptions

    descriptions = builtin_descriptions()
    width = max((len(name) for name in descriptions), default=0)
    for name, text in descriptions.items():
        typer.echo(f"{name:<{width}}  {text}")


@scenarios_app.command("show")
def scenarios_show(
    name: Annotated[str, typer.Argument(help="A built-in scenario's name.")],
) -> None:
    """Print a built-in scenario as a TOML file (every default explicit) to copy and edit."""
    from noeflight.scenario import builtin_path, dump_scenario, load_scenario

    builtin_path(name)  # refuses a name that is not a built-in (a file path is not shown)
    typer.echo(dump_scenario(load_scenario(name)), nl=False)


@app.command()
def check(
    scenario: Annotated[str, typer.Argument(help="A built-in scenario's name or a TOML file.")],
    set_: SetOption = None,
    seed: SeedOption = None,
) -> None:
    """Validate a scenario and build its world, without flying it.

    Exit 0 when it can be flown, 2 with one line per problem when it cannot.
    """
    from noeflight.scenario import load_scenario
    from noeflight.scenario.variation import realize

    loaded, _ = realize(load_scenario(scenario, overrides=set_ or (), seed=seed))
    build_world = _world_builder()
    if build_world is None:
        typer.echo(
            f"{loaded.source}: note: the world was not built (noeflight.world.build is not "
            "available), so random regions and DEM files were checked only by the schema",
            err=True,
        )
    else:
        build_world(loaded)  # raises ScenarioError for a region that cannot be filled, ...
    n_objects = sum(len(getattr(loaded, k)) for k in ("tree", "house", "pole", "wire"))
    typer.echo(
        f"{loaded.source}: ok: {loaded.name!r}, {loaded.terrain.kind} terrain, route of "
        f"{len(loaded.route.waypoints)} waypoints ({loaded.route.length_m():.0f} m), "
        f"{n_objects} placed objects, {len(loaded.region)} random regions, seed {loaded.seed}"
    )


def make_out_dir(path: Path, what: str) -> None:
    """Create the output folder before any work, or refuse (exit 2) naming ``what``."""
    from noeflight.scenario.errors import ScenarioError

    if path.exists() and not path.is_dir():
        raise ScenarioError([f"{what}: {path} is a file, not a folder"])
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        why = getattr(exc, "strerror", None) or str(exc)
        raise ScenarioError([f"{what}: cannot create the folder {path}: {why}"]) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ScenarioError([f"{what}: cannot write into the folder {path}"])


DEFAULT_SCENARIO = "fig6"  # cli.md: `noe fly` flies the paper's Fig. 6 example


def _parse_snapshots(text: str | None) -> list[float]:
    """``--snapshots 12.5,40`` -> [12.5, 40.0]; refused (exit 2) when not numbers >= 0."""
    from noeflight.scenario.errors import ScenarioError

    if not text:
        return []
    times = []
    for part in text.split(","):
        try:
            t = float(part)
        except ValueError:
            t = -1.0
        if not (t >= 0.0):  # also refuses nan
            raise ScenarioError(
                [f"--snapshots: {part.strip()!r} is not a time in seconds >= 0 (e.g. 12.5,40)"]
            )
        times.append(t)
    return times


@app.command()
def fly(
    scenario: Annotated[
        str, typer.Argument(help="A built-in scenario's name or a TOML file.")
    ] = DEFAULT_SCENARIO,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder (default: ./noe-out/<scenario name>/)."),
    ] = None,
    seed: SeedOption = None,
    set_: SetOption = None,
    snapshots: Annotated[
        str | None,
        typer.Option(
            "--snapshots",
            metavar="T1,T2,...",
            help="Save the range image and the inertial database at these times (s).",
        ),
    ] = None,
    movie: Annotated[
        bool, typer.Option("--movie", help="Also render a flythrough movie (MP4, ffmpeg).")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar or table.")] = False,
) -> None:
    """Fly one scenario through the closed loop and write its outputs.

    Writes summary.json, log.parquet, topview.png, the plots and report.html into the output
    folder. Exit 0 whenever the flight was simulated to an end (read `outcome`).
    """
    from noeflight.scenario import load_scenario
    from noeflight.sim.loop import fly as fly_scenario
    from noeflight.sim.result import folder_name
    from noeflight.viz.report import write_outputs
    from noeflight.viz.terminal import FlightProgress, print_summary, stage

    times = _parse_snapshots(snapshots)
    loaded = load_scenario(scenario, overrides=set_ or (), seed=seed)
    # The default folder comes from the name made safe: it never leaves ./noe-out.
    out_dir = out if out is not None else Path("noe-out") / folder_name(loaded.name)
    make_out_dir(out_dir, "--out" if out is not None else f"{loaded.source}: name")
    with FlightProgress(loaded.name, quiet=quiet) as progress:
        result = fly_scenario(loaded, snapshots=times, progress=progress.update)
        progress.finish(result.summary)
    result.save(out_dir)
    end = float(result.summary["flight_time_s"])
    for t in times:
        if t > end:  # said even with --quiet: the user asked for it
            typer.echo(
                f"--snapshots: {t:g} s is after the flight's end ({end:.1f} s): no snapshot",
                err=True,
            )
    what = "writing the pictures, report.html" + (" and the movie (~30 s)" if movie else "")
    with stage(what, quiet=quiet):
        write_outputs(result, out_dir, movie=movie)
    print_summary(result.summary, quiet=quiet)
    if not quiet:
        sm = result.summary
        typer.echo(
            f"{loaded.name}: {sm['outcome']} after {sm['flight_time_s']:.1f} s "
            f"({sm['realtime_factor']:.0f}x real time); outputs in {out_dir}/"
        )


@app.command()
def openair(
    out: Annotated[Path, typer.Option("--out", help="Output folder for openair.parquet.")] = Path(
        "noe-out"
    )
    / "openair",
    plant: Annotated[
        str, typer.Option("--plant", help="The plant flown: generic or jsbsim.")
    ] = "generic",
    figures: Annotated[
        bool,
        typer.Option(
            "--figures",
            help="Also fly a 180 deg hover-turn and print the tracking figures as JSON.",
        ),
    ] = False,
) -> None:
    """Fly the autopilot's open-air demonstration (no obstacles, no guidance).

    From hover: a 15 kt path with 90-degree corners and a 10 m climb, then a hover. Writes its
    time history (one row per slow-loop step) as openair.parquet and prints its tracking.
    """
    from noeflight.scenario.errors import ScenarioError
    from noeflight.sim.openair import run_open_air_demo
    from noeflight.vehicle.plant import PLANT_MODELS

    if plant not in PLANT_MODELS:
        raise ScenarioError([f"--plant: {plant!r} is not a plant ({', '.join(PLANT_MODELS)})"])
    path = run_open_air_demo(out, model=plant)
    typer.echo(f"open-air demonstration flown on {plant}; time history in {path}")
    if figures:
        import json

        from noeflight.sim.openair import tracking_figures

        typer.echo(json.dumps({"plant": plant, **tracking_figures(plant)}, indent=1))


@app.command()
def plant(
    name: Annotated[str, typer.Argument(help="The plant: generic or jsbsim.")],
    scas: Annotated[
        bool, typer.Option("--scas", help="Also the hover eigenvalues with the model's SCAS.")
    ] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON instead.")] = False,
) -> None:
    """Print a plant's identified trim, derivatives and hover eigenvalues (0, 20, 40 kt).

    Both plants are linearised the same way; JSBSim's from its own model (cached on disk).
    """
    from noeflight.scenario.errors import ScenarioError
    from noeflight.vehicle.describe import as_dict, describe, render
    from noeflight.vehicle.plant import PLANT_MODELS

    if name not in PLANT_MODELS:
        raise ScenarioError([f"plant: {name!r} is not a plant (one of {', '.join(PLANT_MODELS)})"])
    d = describe(name, scas=scas)
    if json_out:
        import json

        typer.echo(json.dumps(as_dict(d), indent=1))
    else:
        typer.echo(render(d), nl=False)


@app.command()
def report(
    flight_dir: Annotated[Path, typer.Argument(help="A flight folder written by `noe fly`.")],
    movie: Annotated[bool, typer.Option("--movie", help="Also render the movie.")] = False,
) -> None:
    """Make the pictures and report.html of a saved flight folder again."""
    from noeflight.scenario import load_scenario
    from noeflight.scenario.errors import ScenarioError
    from noeflight.sim.result import FlightResult
    from noeflight.viz.report import write_outputs
    from noeflight.viz.terminal import stage

    if not flight_dir.is_dir():
        raise ScenarioError([f"{flight_dir}: not a folder (give a flight folder of `noe fly`)"])
    if not (flight_dir / "summary.json").is_file():
        raise ScenarioError([f"{flight_dir}: not a flight folder (no summary.json)"])
    scenario_file = flight_dir / "scenario.toml"
    if scenario_file.is_file():  # its problems named by its own path (a missing one below)
        load_scenario(str(scenario_file))
    result = FlightResult.load(flight_dir)  # refuses a damaged folder before saying "writing"
    what = "writing the pictures, report.html" + (" and the movie (~30 s)" if movie else "")
    with stage(what):
        write_outputs(result, flight_dir, movie=movie)  # = report_from_dir, loaded once
    typer.echo(f"{flight_dir}: report written to {flight_dir / 'report.html'}")


@app.command()
def export(
    flight_dir: Annotated[Path, typer.Argument(help="A flight folder written by `noe fly`.")],
    rrd: Annotated[
        bool, typer.Option("--rrd", help="Write DIR/flight.rrd (rerun; noeflight[export]).")
    ] = False,
    mcap: Annotated[
        bool,
        typer.Option("--mcap", help="Write DIR/flight.mcap (Foxglove schemas; noeflight[export])."),
    ] = False,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Write the files into this folder instead of DIR."),
    ] = None,
    sensor: Annotated[
        bool,
        typer.Option(
            "--sensor/--no-sensor",
            help="Fly the scenario again for the range images and the database over time "
            "(checked to be the saved flight), or export the saved track and events only.",
        ),
    ] = True,
) -> None:
    """Replays of a saved flight folder for rerun (--rrd) and Foxglove (--mcap)."""
    import time

    from noeflight.export import MCAP_FILE, RRD_FILE, export_flight
    from noeflight.scenario.errors import ScenarioError

    if not (rrd or mcap):
        raise ScenarioError(["noe export: say --rrd, --mcap or both"])
    target = out if out is not None else flight_dir
    if out is not None:
        make_out_dir(out, "--out")
    t0 = time.perf_counter()
    paths = {
        "rrd": target / RRD_FILE if rrd else None,
        "mcap": target / MCAP_FILE if mcap else None,
    }
    replay = export_flight(flight_dir, rrd=paths["rrd"], mcap=paths["mcap"], sensor=sensor)
    wall = time.perf_counter() - t0
    for p in paths.values():
        if p is not None:
            typer.echo(f"{p}: {p.stat().st_size / 1e6:.1f} MB")
    typer.echo(
        f"{flight_dir}: exported in {wall:.1f} s ({len(replay.range_images)} range images, "
        f"{len(replay.databases)} database maps, {len(replay.result.events)} events)"
    )


@app.command()
def campaign(
    spec: Annotated[str, typer.Argument(help="The campaign spec (TOML), see cli.md.")],
    out: Annotated[
        str, typer.Option("--out", help="Output folder; running again into it resumes.")
    ],
    workers: Annotated[
        int | None,
        typer.Option("--workers", help="Local worker processes (default: the cores).", min=1),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            help="Hand the flights to a running Dask scheduler (e.g. tcp://host:8786).",
        ),
    ] = None,
    keep_flights: Annotated[
        bool, typer.Option("--keep-flights", help="Also write each flight's folder.")
    ] = False,
) -> None:
    """Many flights (Monte Carlo), in parallel and resumable: DIR/results.parquet, summary.md.

    Flights that fail are recorded (status, error) and the campaign goes on; exit 0.
    """
    from noeflight.campaign import run_campaign

    run_campaign(spec, out, workers=workers, scheduler=scheduler, keep_flights=keep_flights)


def _world_builder() -> Any:
    """``noeflight.world.build.build_world``, or None while that module does not exist."""
    try:
        from noeflight.world.build import build_world
    except ModuleNotFoundError as exc:
        if exc.name in ("noeflight.world.build", "noeflight.world"):
            return None
        raise  # a dependency of the world builder is missing: a bug, not a user error
    return build_world


def main() -> None:
    """The console script ``noe``: prunes the numba cache folders of old source states
    (``noeflight._jit``; importing the package never touches them), then runs the command."""
    from noeflight._jit import prune_cache_dirs

    prune_cache_dirs()
    app()


if __name__ == "__main__":
    main()
