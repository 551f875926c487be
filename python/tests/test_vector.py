"""The vectorised environment: shapes, same-step autoreset, seeds, threads."""

import numpy as np
import pytest

import herding


def drive(env, steps, seed=9):
    states, _ = env.reset(seed=seed)
    out = []
    for _ in range(steps):
        actions = np.stack([states[:, 0], -states[:, 1], 0.3 * states[:, 2], 0 * states[:, 0], 0.5 + 0 * states[:, 0]], 1)
        states, rewards, terminated, truncated, info = env.step(actions)
        out.append((states.copy(), rewards.copy(), terminated.copy(), truncated.copy(), info))
    return out


def test_shapes_and_spaces():
    env = herding.VecHerdingEnv(4, threads=2)
    states, info = env.reset(seed=0)
    assert states.shape == (4, 12) and states.dtype == np.float32
    assert env.observation_space.shape == (4, 12) and env.single_action_space.shape == (5,)
    assert list(info["mission_seed"]) == [0, 1, 2, 3]
    states, rewards, terminated, truncated, info = env.step(np.zeros((4, 5), dtype=np.float32))
    assert rewards.shape == (4,) and terminated.dtype == bool and truncated.shape == (4,)


def test_environment_k_runs_the_mission_of_seed_plus_k():
    vector = herding.VecHerdingEnv(3, threads=2, step_cap=1000)
    states, _ = vector.reset(seed=40)
    single = herding.HerdingEnv()
    for k in range(3):
        alone, _ = single.reset(options={"mission_seed": 40 + k})
        np.testing.assert_array_equal(states[k], alone)
    action = np.full(5, 0.2, dtype=np.float32)
    for _ in range(25):
        states, rewards, *_ = vector.step(np.tile(action, (3, 1)))
        alone, reward, *_ = single.step(action)
    np.testing.assert_array_equal(states[2], alone)
    assert rewards[2] == reward


def test_same_step_autoreset_keeps_the_final_observation():
    env = herding.VecHerdingEnv(3, threads=1, step_cap=10)
    steps = drive(env, 12)
    states, rewards, terminated, truncated, info = steps[9]
    assert truncated.all() and not terminated.any()
    assert info["_final_obs"].all() and info["final_obs"].shape == (3, 12)
    assert not np.array_equal(info["final_obs"], states), "the returned states start new episodes"
    np.testing.assert_array_equal(info["episode"]["l"], [10, 10, 10])
    assert "final_obs" not in steps[10][4], "no episode ended on the next step"
    # The new episode of env 0 is episode 1, the mission of seed 9 + 0 + 3 * 1.
    alone, _ = herding.HerdingEnv(step_cap=10).reset(options={"mission_seed": 12})
    np.testing.assert_array_equal(states[0], alone)


def test_the_same_seed_gives_the_same_run_on_one_or_two_threads():
    one = drive(herding.VecHerdingEnv(5, threads=1, step_cap=30), 40)
    two = drive(herding.VecHerdingEnv(5, threads=2, step_cap=30), 40)
    for a, b in zip(one, two):
        for x, y in zip(a[:4], b[:4]):
            np.testing.assert_array_equal(x, y)


def test_bad_input_raises():
    with pytest.raises(ValueError, match="num_envs"):
        herding.VecHerdingEnv(0)
    env = herding.VecHerdingEnv(2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 5)))
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full((2, 5), np.nan))
