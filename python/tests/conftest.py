"""Shared helpers of the Python package's tests."""

import numpy as np


def rollout(env, policy, seed, steps=None):
    """Runs `policy(state)` in a Gymnasium env from `reset(options={"mission_seed": seed})`;
    returns (states, rewards, final info)."""
    state, _ = env.reset(options={"mission_seed": seed})
    states, rewards, info = [state], [], {}
    done, k = False, 0
    while not done and (steps is None or k < steps):
        state, reward, terminated, truncated, info = env.step(policy(state))
        states.append(state)
        rewards.append(reward)
        done = terminated or truncated
        k += 1
    return np.array(states), np.array(rewards), info
