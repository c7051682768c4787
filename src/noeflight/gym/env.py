"""``NoeEnv``: the closed loop of `noe fly` as a Gymnasium environment (docs/gym.md).

One step is one guidance cycle (0.1 s at the default 10 Hz). The environment drives the very
loop ``noe fly`` flies (``sim.loop.flight_cycles``: sense -> map -> guide -> safety layer ->
autopilot -> plant -> judge), with ``gym.law.CommandLaw`` as its guidance law: the agent's
command replaces Fig. 3's path selection, and everything after it (the altitude profile's
speed limits, the safety layer, the autopilot, the world, the sensor) is the same code.

Action (``Box``, float32 bounds; SI): ``[bearing_rad, speed_mps, height_m]`` =
``GuidanceCommand``: the path bearing relative to the reference bearing (positive to the
right), the speed V_d, the height above the altitude profile (law.py says what each does).

Observation (``Dict`` of float32 ``Box``es with finite bounds, values clipped into them):

=========================== ======= =================================================== =====
key                         shape   what                                                unit
=========================== ======= =================================================== =====
``range_map_m``             (n,)    the paper's 2D range map from the inertial database: m
                                    per azimuth bin about the heading (bin k at
                                    ``range_map_bearings_rad[k]`` from the nose, left
                                    to right), range to an obstacle or an unknown cell,
                                    ``range_map_max_m`` when none
``reference_distance_m``    (1,)    to the reference point                              m
``reference_bearing_rad``   (1,)    of the reference point from the nose (+ right)      rad
``cross_track_m``           (1,)    distance from the route                             m
``route_remaining_m``       (1,)    route length beyond the helicopter's progress       m
``velocity_mps``            (3,)    forward, right, down in the heading frame           m/s
``attitude_rad``            (2,)    roll, pitch                                         rad
``yaw_rate_radps``          (1,)    body yaw rate                                       rad/s
``height_above_database_m`` (1,)    centre of gravity above the database's surface      m
``seen_fraction``           (1,)    of the database cells within ``range_map_max_m``:   1
                                    known (a return, or looked over)
=========================== ======= =================================================== =====

Reward: ``sum(weight[k] * info["reward_terms"][k])`` over ``RewardWeights``' names.
``terminated`` on reached, collided or diverged; ``truncated`` on timeout (the scenario's
``flight.max_time_s`` or the loop's default). ``info``: ``t_s``, ``mode``, ``reward_terms``,
and at the end ``outcome``; ``env.unwrapped.last_result`` is the ``FlightResult`` of the last
finished episode (the same object ``noe fly`` saves).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from noeflight.frames import quat_to_euler
from noeflight.guidance.range_map import compute_range_map, sector_layout
from noeflight.gym.law import CommandLaw, GuidanceCommand
from noeflight.gym.params import NoeEnvParams, SensorMode
from noeflight.scenario.schema import Scenario
from noeflight.scenario.variation import realize
from noeflight.sensing.true_map import TrueMapSensor
from noeflight.sim.loop import FlightSetup, GuidanceTick, flight_cycles, prepare
from noeflight.sim.outcome import Outcome
from noeflight.sim.result import FlightResult
from noeflight.vehicle.state import I_RATE_R, SL_P, SL_Q, SL_V
from noeflight.world.build import build_world

FAMILY_PREFIX = "family:"  # an episode source "family:walls" is every scene of that family

ScenarioSource = str | Scenario


def load_sources(sources: ScenarioSource | Sequence[ScenarioSource]) -> list[Scenario]:
    """The scenarios episodes are drawn from: built-in names, scenario files, ``Scenario``
    objects, and ``"family:NAME"`` (every scene of ``noeflight.scenario.families``' NAME)."""
    from noeflight.scenario.families import family
    from noeflight.scenario.load import load_scenario

    items = [sources] if isinstance(sources, str | Scenario) else list(sources)
    out: list[Scenario] = []
    for item in items:
        if isinstance(item, Scenario):
            out.append(item)
        elif item.startswith(FAMILY_PREFIX):
            out += [scene.scenario for scene in family(item[len(FAMILY_PREFIX) :])]
        else:
            out.append(load_scenario(item))
    if not out:
        raise ValueError("no scenario to draw episodes from")
    return out


class NoeEnv(gym.Env):
    """The closed loop of `noe fly`, stepped one guidance cycle at a time (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenarios: ScenarioSource | Sequence[ScenarioSource] = "fig6",
        params: NoeEnvParams | None = None,
        reward_weights: Mapping[str, float] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError("NoeEnv renders nothing (use `noe export` on a flight folder)")
        self.params = params if params is not None else NoeEnvParams()
        P = self.params
        self.sensor_mode = SensorMode(P.sensor)
        self.weights = P.reward if reward_weights is None else P.reward.with_keys(reward_weights)
        self.scenarios = load_sources(scenarios)
        layouts = {self._layout(sc) for sc in self.scenarios}
        if len(layouts) != 1:
            raise ValueError(
                "the scenarios' range maps differ (guidance.range_map_sector_deg, "
                "range_map_step_deg, range_map_max_m): one observation space needs one layout"
            )
        (n_bins, step, max_range, rel0) = layouts.pop()
        self.range_map_bearings_rad = (
            (rel0 + step * np.arange(n_bins) + math.pi) % (2 * math.pi) - math.pi
        ).astype(np.float32)
        f32 = np.float32
        D, V, H = P.distance_bound_m, P.speed_bound_mps, P.height_bound_m

        def box(lo, hi, n=1):
            return spaces.Box(np.full(n, lo, f32), np.full(n, hi, f32), dtype=f32)

        self.observation_space = spaces.Dict(
            {
                "range_map_m": box(0.0, max_range, n_bins),
                "reference_distance_m": box(0.0, D),
                "reference_bearing_rad": box(-math.pi, math.pi),
                "cross_track_m": box(0.0, D),
                "route_remaining_m": box(0.0, D),
                "velocity_mps": box(-V, V, 3),
                "attitude_rad": box(-math.pi, math.pi, 2),
                "yaw_rate_radps": box(-P.rate_bound_radps, P.rate_bound_radps),
                "height_above_database_m": box(-H, H),
                "seen_fraction": box(0.0, 1.0),
            }
        )
        b = math.radians(P.max_bearing_deg)
        self.action_space = spaces.Box(
            np.array([-b, 0.0, 0.0], f32),
            np.array([b, P.max_speed_mps, P.max_height_m], f32),
            dtype=f32,
        )
        self._action_lo = self.action_space.low.astype(np.float64)
        self._action_hi = self.action_space.high.astype(np.float64)
        self._world_key: tuple | None = None
        self._world = None
        self._cycles = None
        self.setup: FlightSetup | None = None
        self.law: CommandLaw | None = None
        self.tick: GuidanceTick | None = None
        self.last_result: FlightResult | None = None

    @staticmethod
    def _layout(sc: Scenario) -> tuple:
        gp = sc.guidance_params()
        az0, step, n, _full = sector_layout(0.0, gp)
        return (n, step, float(gp.range_map_max_m), az0)

    # ------------------------------------------------------------------ episodes
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._stop()
        rng = self.np_random
        options = options or {}
        if "scenario_index" in options:
            index = int(options["scenario_index"])
        else:
            index = int(rng.integers(len(self.scenarios)))
        sc = self.scenarios[index]
        if self.params.reseed:
            sc = sc.model_copy(update={"seed": int(rng.integers(0, 2**31 - 1))})
        sc, _ = realize(sc)  # a [variation] table: this episode's scene, drawn from its seed
        key = (index, sc.seed)
        if key != self._world_key:  # the world holds no flight's state: kept while it fits
            if self._world is not None:
                self._world.close()
            self._world, self._world_key = build_world(sc), key
        setup = prepare(sc, sensor_threads=self.params.sensor_threads, world=self._world)
        gp = setup.scenario.guidance_params()
        law = CommandLaw(
            self.params,
            gp,
            setup.body,
            sc.route.waypoints,
            sc.flight.speed_mps,
            sc.flight.clearance_m,
        )
        setup.guidance = law
        if self.sensor_mode is SensorMode.TRUE_MAP:
            setup.sensor = TrueMapSensor(
                setup.world, setup.database, self.params.true_map_samples_per_cell
            )
            setup.suite = None  # the true map stands in for a [[sensor]] suite too
        self.setup, self.law, self.scenario_index = setup, law, index
        self._gp = gp
        self._dt = setup.schedule.dt
        r = int(math.ceil(gp.range_map_max_m / setup.database.cell_m))
        ii, jj = np.mgrid[-r : r + 1, -r : r + 1]
        self._disc = (ii * ii + jj * jj) * setup.database.cell_m**2 <= gp.range_map_max_m**2
        self._disc_r = r
        self._cycles = flight_cycles(setup)
        self.tick = next(self._cycles)
        obs = self._observe(self.tick.k, self.tick.x, self.tick.psi_rad)
        self._progress = law._progress_m  # the first cycle's progress is the start's
        self._near = 0
        return obs, {"t_s": self.tick.t_s, "scenario": sc.name, "seed": sc.seed}

    def step(self, action):
        if self._cycles is None:
            raise RuntimeError("step() before reset(), or after the episode ended")
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), self._action_lo,
                    self._action_hi)  # fmt: skip
        return self.step_command(GuidanceCommand(float(a[0]), float(a[1]), float(a[2])))

    def step_command(self, command: GuidanceCommand):
        """``step`` with the action as a ``GuidanceCommand`` (not clipped: the caller's own),
        which may also name the segment's end (``GuidanceCommand.end_ne``)."""
        if self._cycles is None:
            raise RuntimeError("step() before reset(), or after the episode ended")
        self.law.command = command
        k_prev = self.tick.k
        result: FlightResult | None = None
        try:
            self.tick = next(self._cycles)
        except StopIteration as end:
            result = end.value
        heli = self.setup.helicopter
        if result is None:
            k, x, psi, near = self.tick.k, self.tick.x, self.tick.psi_rad, self.tick.near_misses
        else:
            self._cycles = None
            self.last_result = result
            x = np.nan_to_num(np.asarray(heli.x, dtype=float))
            k = int(round(float(result.summary["flight_time_s"]) / self._dt))
            psi = float(quat_to_euler(x[SL_Q])[2])
            near = int(result.summary["near_misses"])
        obs = self._observe(k, x, psi)
        outcome = Outcome(result.summary["outcome"]) if result is not None else None
        p = x[SL_P]
        ground = float(self.setup.world.ground_height(np.array([p[0]]), np.array([p[1]]))[0])
        terms = {
            "progress": self.law._progress_m - self._progress,
            "exposure": (-float(p[2]) - ground) * (k - k_prev) * self._dt,
            "near_miss": float(near - self._near),
            "collision": 1.0 if outcome is Outcome.COLLIDED else 0.0,
        }
        self._progress = self.law._progress_m
        self._near = near
        w = self.weights
        reward = sum(getattr(w, name) * v for name, v in terms.items())
        info: dict[str, Any] = {"t_s": k * self._dt, "reward_terms": terms}
        mode = self.law._mode
        info["mode"] = mode if mode is not None else ""
        terminated = truncated = False
        if outcome is not None:
            info["outcome"] = outcome.value
            truncated = outcome is Outcome.TIMEOUT
            terminated = not truncated
        return obs, float(reward), terminated, truncated, info

    def close(self) -> None:
        self._stop()
        if self._world is not None:
            self._world.close()
            self._world, self._world_key = None, None

    def _stop(self) -> None:
        """End an episode still in the air (nothing left casting into its sensor)."""
        if self._cycles is not None:
            self._cycles.close()
            self._cycles = None
            self.setup.sensor.settle()

    # ------------------------------------------------------------------ observation
    def _observe(self, k: int, x: np.ndarray, psi: float) -> dict[str, np.ndarray]:
        P = self.params
        law, db = self.law, self.setup.database
        p_W, v_W = x[SL_P], x[SL_V]
        situ = law.situation(k, p_W, v_W, psi)
        rmap = compute_range_map(db, situ.p_ne, psi, self._gp)
        route = law._prepared_route()
        remaining = float(route.s_cum_m[-1]) - situ.reference.progress_m
        rel = (situ.reference_bearing_rad - psi + math.pi) % (2 * math.pi) - math.pi
        c, s = math.cos(psi), math.sin(psi)
        vn, ve, vd = float(v_W[0]), float(v_W[1]), float(v_W[2])
        euler = quat_to_euler(x[SL_Q])
        h_db = -float(p_W[2]) - db.height_at_point(situ.p_ne[0], situ.p_ne[1])
        D, V, H = P.distance_bound_m, P.speed_bound_mps, P.height_bound_m
        R = P.rate_bound_radps

        def one(v, lo, hi):
            return np.array([min(max(v, lo), hi)], dtype=np.float32)

        return {
            "range_map_m": np.clip(rmap.range_m, 0.0, rmap.max_range_m).astype(np.float32),
            "reference_distance_m": one(situ.reference_distance_m, 0.0, D),
            "reference_bearing_rad": one(rel, -math.pi, math.pi),
            "cross_track_m": one(situ.reference.cross_track_m, 0.0, D),
            "route_remaining_m": one(remaining, 0.0, D),
            "velocity_mps": np.clip([c * vn + s * ve, -s * vn + c * ve, vd], -V, V).astype(
                np.float32
            ),
            "attitude_rad": np.clip(euler[:2], -math.pi, math.pi).astype(np.float32),
            "yaw_rate_radps": one(float(x[I_RATE_R]), -R, R),
            "height_above_database_m": one(h_db, -H, H),
            "seen_fraction": one(self._seen_fraction(db, situ.p_ne), 0.0, 1.0),
        }

    def _seen_fraction(self, db, p_ne) -> float:
        i, j, inside = db.cell_index(np.array([p_ne[0]]), np.array([p_ne[1]]))
        if not inside[0]:
            return 0.0
        i, j, r = int(i[0]), int(j[0]), self._disc_r
        n = db.n_cells
        i0, i1, j0, j1 = max(0, i - r), min(n, i + r + 1), max(0, j - r), min(n, j + r + 1)
        disc = self._disc[i0 - i + r : i1 - i + r, j0 - j + r : j1 - j + r]
        known = db.seen[i0:i1, j0:j1] | np.isfinite(db.ceiling[i0:i1, j0:j1])
        return float(np.count_nonzero(known & disc)) / float(np.count_nonzero(self._disc))

    # ------------------------------------------------------------------ for expert policies
    def view(self) -> dict[str, Any]:
        """The privileged state at the current cycle, for policies that need more than the
        observation (the paper's law, ``gym.policy.PaperLawPolicy``): the plant state ``x``,
        ``p_W``, ``v_W``, ``psi_rad``, the inertial ``database``, the float64
        ``reference_bearing_rad`` and the ``setup``."""
        t = self.tick
        situ = self.law.situation(t.k, t.x[SL_P], t.x[SL_V], t.psi_rad)
        return {
            "x": t.x,
            "p_W": t.x[SL_P],
            "v_W": t.x[SL_V],
            "psi_rad": t.psi_rad,
            "database": self.setup.database,
            "reference_bearing_rad": situ.reference_bearing_rad,
            "setup": self.setup,
        }
