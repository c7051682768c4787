"""The Gymnasium environment (noeflight.gym): the checker, seeding, the vector API, the reward
terms, how episodes end, and the paper's law as a policy flying fig7 as `noe fly` does."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import noeflight.gym  # noqa: F401  (registers noeflight/Noe-v0)
from noeflight.gym import NoeEnv, NoeEnvParams, PaperLawPolicy, RewardWeights, SensorMode
from noeflight.scenario.load import load_scenario
from noeflight.sim.flight_stats import polyline_distances
from noeflight.sim.loop import fly

SHORT = str(Path(__file__).parent / "data" / "scenarios" / "gym_short.toml")


def _run(env, seed, n, action_seed=0):
    """n steps of seeded random actions; the observations, rewards and flags."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(action_seed)
    out = [(obs, 0.0, False, False, info)]
    for _ in range(n):
        step = env.step(env.action_space.sample())
        out.append(step)
        if step[2] or step[3]:
            break
    return out


def test_check_env_passes():
    env = NoeEnv(SHORT)
    check_env(env, skip_render_check=True)  # raises on any failure
    env.close()


def test_check_env_passes_through_make_with_the_true_map():
    env = gym.make(
        "noeflight/Noe-v0", scenarios=SHORT, params=NoeEnvParams(sensor=SensorMode.TRUE_MAP)
    )
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    # the first frame of the true map fills the whole window: every cell is known
    assert obs["seen_fraction"][0] == 1.0
    env.close()


def test_the_same_seed_gives_the_same_episode_bit_for_bit_and_another_seed_another():
    a, b = NoeEnv(SHORT), NoeEnv(SHORT)
    ra, rb = _run(a, 7, 25), _run(b, 7, 25)
    assert len(ra) == len(rb)
    for (oa, wa, *_), (ob, wb, *_) in zip(ra, rb, strict=True):
        assert wa == wb
        for key in oa:
            assert oa[key].tobytes() == ob[key].tobytes(), key
    other = _run(b, 8, 1)
    assert other[0][4]["seed"] != ra[0][4]["seed"]  # a new world (the trees move)
    a.close()
    b.close()


def test_observation_has_its_documented_layout_and_stays_in_bounds():
    env = NoeEnv(SHORT)
    steps = _run(env, 0, 30)
    assert env.observation_space["range_map_m"].shape == (360,)  # 1 deg bins, full circle
    # bins from the nose: -180 deg (behind, from the left) to +179 deg, left to right
    assert env.range_map_bearings_rad[180] == 0.0
    assert np.isclose(env.range_map_bearings_rad[0], -np.pi)
    for obs, *_ in steps:
        assert env.observation_space.contains(obs)
    first = steps[0][0]
    # at the start: on the route, the reference point straight ahead, 6 s x 15 kt away
    assert first["cross_track_m"][0] < 1e-3
    assert abs(first["reference_bearing_rad"][0]) < 1e-3
    assert first["reference_distance_m"][0] == pytest.approx(6.0 * 15 * 1852 / 3600, rel=1e-3)
    assert first["route_remaining_m"][0] == pytest.approx(80.0, abs=1e-3)
    assert first["velocity_mps"][0] == pytest.approx(15 * 1852 / 3600, rel=1e-3)
    assert 0.0 < first["seen_fraction"][0] < 0.5  # one frame's cone of a 150 m disc
    env.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_api_steps_two_environments(mode):
    envs = gym.make_vec("noeflight/Noe-v0", num_envs=2, vectorization_mode=mode, scenarios=SHORT)
    obs, info = envs.reset(seed=[1, 2])
    assert obs["range_map_m"].shape == (2, 360)
    envs.action_space.seed(0)
    for _ in range(5):
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert reward.shape == (2,) and obs["velocity_mps"].shape == (2, 3)
    terms = {k for k in info["reward_terms"] if not k.startswith("_")}  # "_k": the vector's mask
    assert terms == set(RewardWeights.names())
    assert info["reward_terms"]["progress"].shape == (2,)
    envs.close()


def test_reward_is_the_weighted_sum_of_named_terms():
    env = NoeEnv(SHORT, reward_weights={"progress": 2.0, "exposure": -1.0})
    steps = _run(env, 0, 10)
    for _, reward, _, _, info in steps[1:]:
        t = info["reward_terms"]
        expect = 2.0 * t["progress"] - t["exposure"] - 10.0 * t["near_miss"] - 100 * t["collision"]
        assert reward == pytest.approx(expect, abs=1e-12)
        assert t["progress"] >= 0.0
        # ~3 m above the ground for one 0.1 s step (the 10 ft clearance plus the skids)
        assert 0.2 < t["exposure"] < 0.6
    with pytest.raises(ValueError, match="reward weight.*speed.*progress, exposure"):
        NoeEnv(SHORT, reward_weights={"speed": 1.0})
    env.close()


def test_timeout_truncates_and_reaching_the_goal_terminates():
    # speed 0: hover-turns on the spot until the 15 s limit
    env = NoeEnv(SHORT)
    env.reset(seed=0)
    n = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.array([0.0, 0.0, 0.0], np.float32))
        n += 1
        if terminated or truncated:
            break
    assert (terminated, truncated, info["outcome"]) == (False, True, "timeout")
    # 15 s of 0.1 s cycles, and the loop's last tick (it flies k = 0 .. 1500 inclusive)
    assert n == 151
    assert env.unwrapped.last_result.summary["flight_time_s"] == 15.0
    # the paper's law over the same environment reaches the goal
    env = NoeEnv(SHORT, NoeEnvParams(reseed=False))
    policy = PaperLawPolicy(env)
    obs, _ = env.reset(seed=0)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            break
    assert (terminated, truncated, info["outcome"]) == (True, False, "reached")
    assert env.unwrapped.last_result.summary["outcome"] == "reached"
    assert total > 60.0  # ~70 m of progress (goal radius 10 m), little exposure
    env.close()


@pytest.fixture(scope="module")
def fig7_fly():
    return fly(load_scenario("fig7"))


def _policy_flight(exact: bool):
    env = NoeEnv("fig7", NoeEnvParams(reseed=False))
    policy = PaperLawPolicy(env)
    obs, _ = env.reset(seed=0)
    while True:
        if exact:
            obs, _, terminated, truncated, _ = env.step_command(policy.command())
        else:
            obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            break
    env.close()
    return env.last_result


@pytest.mark.slow
def test_paper_law_policy_with_its_segment_end_flies_fig7_bit_for_bit(fig7_fly):
    result = _policy_flight(exact=True)
    for col in ("t_s", "north_m", "east_m", "h_m", "speed_mps"):
        assert result.column(col).tobytes() == fig7_fly.column(col).tobytes(), col


@pytest.mark.slow
def test_paper_law_policy_through_the_box_action_flies_fig7_within_a_few_metres(fig7_fly):
    result = _policy_flight(exact=False)
    assert result.summary["outcome"] == fig7_fly.summary["outcome"] == "reached"
    t = np.intersect1d(np.round(result.column("t_s"), 6), np.round(fig7_fly.column("t_s"), 6))
    n = len(t)
    d = np.hypot(
        result.column("north_m")[:n] - fig7_fly.column("north_m")[:n],
        result.column("east_m")[:n] - fig7_fly.column("east_m")[:n],
    )
    # identical until the first turn (the segment's end: the only difference) ...
    first = int(np.argmax(d > 0.0))
    assert t[first] > 7.0
    # ... then on the same track within a few metres (measured: 1.3 m): the distance of each
    # position from the reference's track, not at the same time (a cycle's difference in the
    # turns puts the two flights a second apart along it)
    ref_track = np.column_stack([fig7_fly.column("north_m"), fig7_fly.column("east_m")])[::5]
    off_track = polyline_distances(
        np.ascontiguousarray(ref_track),
        np.ascontiguousarray(result.column("north_m")),
        np.ascontiguousarray(result.column("east_m")),
    )
    assert 0.0 < off_track.max() < 5.0
    kinds = [e.kind for e in result.events if e.kind in ("turn_left", "turn_right")]
    ref_kinds = [e.kind for e in fig7_fly.events if e.kind in ("turn_left", "turn_right")]
    assert kinds[:1] == ref_kinds[:1] == ["turn_left"]


def test_random_policy_example_runs(capsys):
    import runpy

    ns = runpy.run_path(str(Path(__file__).parent.parent / "examples" / "gym" / "random_policy.py"))
    ns["main"](SHORT, "1")
    line = capsys.readouterr().out.strip()
    assert line.startswith("episode 0 (scenario seed ") and "progress" in line
