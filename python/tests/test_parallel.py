"""The PettingZoo parallel environment: API test, per-defender states and rewards."""

import numpy as np
import pytest

pettingzoo = pytest.importorskip("pettingzoo")
from pettingzoo.test import parallel_api_test  # noqa: E402

import herding  # noqa: E402


def test_passes_pettingzoo_parallel_api_test():
    parallel_api_test(herding.HerdingParallelEnv(step_cap=200), num_cycles=300)


def test_one_agent_per_defender():
    env = herding.HerdingParallelEnv(defenders__count=10)
    observations, infos = env.reset(seed=3)
    assert env.agents == [f"defender_{i}" for i in range(10)]
    assert all(o.shape == (12,) and o.dtype == np.float32 for o in observations.values())


def test_everyone_acting_alike_is_the_single_agent_env():
    team = herding.HerdingParallelEnv()
    single = herding.HerdingEnv()
    observations, _ = team.reset(options={"mission_seed": 21})
    state, _ = single.reset(options={"mission_seed": 21})
    np.testing.assert_array_equal(observations["defender_0"], state)
    action = np.array([0.3, 0.1, -0.2, 0.0, 0.4], dtype=np.float32)
    for _ in range(30):
        observations, rewards, *_ = team.step({agent: action for agent in team.agents})
        state, reward, *_ = single.step(action)
    np.testing.assert_array_equal(observations["defender_0"], state)
    assert rewards["defender_0"] == reward


def test_each_defender_decides_on_its_own_state():
    env = herding.HerdingParallelEnv(init="front")
    policy = herding.Policy.load()
    surrounded = 0
    for seed in range(4):
        observations, _ = env.reset(options={"mission_seed": seed})
        while env.agents:
            actions = {agent: policy(observations[agent]) for agent in env.agents}
            observations, rewards, terminations, truncations, infos = env.step(actions)
            assert len(set(rewards.values())) >= 1
        surrounded += infos["defender_0"]["outcome"] == "surrounded"
    assert surrounded >= 3
