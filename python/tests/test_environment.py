"""The Gymnasium environment: API conformance, determinism, rendering, bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import herding
from conftest import rollout


def test_passes_gymnasium_env_checker():
    env = gym.make("herding/Herding-v0", render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)


def test_spaces_are_the_normalised_state_and_action():
    env = herding.HerdingEnv()
    assert env.observation_space.shape == (12,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (5,)
    assert (env.defenders, env.attackers) == (8, 3)
    assert env.dt == pytest.approx(0.1)


def test_the_same_mission_seed_gives_the_same_trajectory():
    policy = lambda s: np.array([s[0], -s[1], 0.5, 0.0, -0.2], dtype=np.float32)
    a = rollout(herding.HerdingEnv(), policy, seed=11, steps=200)
    b = rollout(herding.HerdingEnv(), policy, seed=11, steps=200)
    c = rollout(herding.HerdingEnv(), policy, seed=12, steps=200)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_gymnasium_seeding_is_reproducible():
    env = herding.HerdingEnv()
    first, info1 = env.reset(seed=5)
    second, info2 = env.reset(seed=5)
    np.testing.assert_array_equal(first, second)
    assert info1["mission_seed"] == info2["mission_seed"]


def test_the_shipped_policy_surrounds_from_the_front():
    policy = herding.Policy.load()
    outcomes = [rollout(herding.HerdingEnv(init="front"), policy, seed)[2].get("outcome") for seed in range(6)]
    assert outcomes.count("surrounded") >= 5, outcomes


def test_the_step_cap_truncates_and_a_surround_terminates():
    env = herding.HerdingEnv(step_cap=15)
    states, rewards, info = rollout(env, lambda s: np.zeros(5), seed=3)
    assert len(rewards) == 15 and info["step"] == 15 and info["outcome"] is None
    assert np.all(rewards <= 0.0), "the shaping terms are costs"


def test_static_reward_differs_from_the_state_dependent_one():
    # The two agree until the non-escape angle passes π (SPEC.md §7), which the shipped
    # policy reaches before the loop closes.
    policy = herding.Policy.load()
    paper = rollout(herding.HerdingEnv(reward="state-dependent", init="front"), policy, seed=2)[1]
    static = rollout(herding.HerdingEnv(reward="static", init="front"), policy, seed=2)[1]
    assert paper.shape == static.shape
    np.testing.assert_array_equal(paper[:5], static[:5])
    assert not np.allclose(paper, static)


def test_overrides_reach_the_scenario():
    env = herding.HerdingEnv(defenders__count=10, overrides={"model.sensing.kalman": False})
    assert env.defenders == 10
    defenders, attackers = (env.reset(seed=0), env.positions())[1]
    assert defenders.shape == (10, 2) and attackers.shape == (3, 2)


def test_render_returns_the_trajectory_figure():
    env = herding.HerdingEnv(render_mode="rgb_array")
    rollout(env, lambda s: np.zeros(5), seed=4, steps=40)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.min() < 100 < image.max(), "something is drawn on the white page"
    assert herding.HerdingEnv().render() is None


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"scenario": "no-such-scenario"}, "no-such-scenario"),
        ({"defenders__count": 10000}, "count"),
        ({"overrides": {"model.no_such_key": 1}}, "no_such_key"),
        ({"reward": "sparse"}, "reward"),
        ({"init": "sideways"}, "init"),
        ({"team": "/no/such/checkpoint"}, "/no/such/checkpoint"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_settings_raise_a_clear_error(kwargs, message):
    with pytest.raises((ValueError, FileNotFoundError), match=message):
        herding.HerdingEnv(**kwargs)


def test_a_nan_action_or_a_step_before_reset_is_refused():
    env = herding.HerdingEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(5))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0, 0, 0, 0]))
    with pytest.raises(ValueError):
        env.step(np.zeros(4))


def test_the_shipped_team_rule_builds_and_steps():
    env = herding.HerdingEnv(team="shipped")
    env.reset(seed=0)
    state, reward, *_ = env.step(np.zeros(5))
    assert state.shape == (12,) and np.isfinite(reward)


def test_registered_with_gymnasium_make():
    env = gym.make("herding/Herding-v0", init="front")
    state, _ = env.reset(seed=1)
    assert state.shape == (12,)
