"""The Gymnasium vector environment: many missions stepped in Rust across threads."""

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _native
from .environment import ACTION_DIM, action_space, observation_space
from .scenario import native_settings


class VecHerdingEnv(VectorEnv):
    """``num_envs`` missions of one scenario, stepped together in Rust.

    The Rust side steps the missions on ``threads`` threads (0: one per core) with the
    interpreter released; Python sees one numpy array per quantity and does no work per
    environment. Environments reset themselves in the step that ends their episode
    (Gymnasium's ``SAME_STEP`` autoreset): the returned observation is then the next
    episode's first, and ``info["final_obs"]`` (with the mask ``info["_final_obs"]``) holds
    the last one. ``info["episode"]`` gives the return ``r`` and length ``l`` of the episodes
    that ended (mask ``info["_episode"]``), ``info["surrounded"]`` whether they succeeded.

    Environment k's episode e runs the mission of seed ``s + k + num_envs * e`` after
    ``reset(seed=s)``, whatever the number of threads. Other settings: :class:`HerdingEnv`.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs, scenario="train", threads=0, **settings):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self._native = _native.VecEnv(int(num_envs), int(threads), native_settings(scenario, **settings))
        self.num_envs = int(num_envs)
        self.threads = self._native.threads
        self.single_observation_space = observation_space()
        self.single_action_space = action_space()
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._seed_rng = np.random.default_rng()

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._seed_rng = np.random.default_rng(seed)
        options = options or {}
        if "mission_seed" in options:
            base = int(options["mission_seed"])
        elif seed is not None and not isinstance(seed, (list, tuple)):
            base = int(seed)
        else:
            base = int(self._seed_rng.integers(0, 2**62))
        self._returns[:] = 0.0
        self._lengths[:] = 0
        states = self._native.reset(base)
        return states, {"mission_seed": np.arange(self.num_envs, dtype=np.uint64) + np.uint64(base)}

    def step(self, actions):
        actions = np.clip(np.asarray(actions, dtype=np.float32).reshape(self.num_envs, ACTION_DIM), -1.0, 1.0)
        states, final, rewards, terminated, truncated, surrounded, steps = self._native.step(
            np.ascontiguousarray(actions)
        )
        done = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        info = {}
        if done.any():
            info["final_obs"] = final
            info["_final_obs"] = done
            info["episode"] = {"r": np.where(done, self._returns, 0.0), "l": np.where(done, self._lengths, 0)}
            info["_episode"] = done
            info["surrounded"] = surrounded
            info["_surrounded"] = done
            self._returns[done] = 0.0
            self._lengths[done] = 0
        return states, rewards, terminated, truncated, info

    def close_extras(self, **kwargs):
        self._native = None
