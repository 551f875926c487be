"""The PettingZoo parallel environment: one agent per defender (the distributed view)."""

import functools

import numpy as np
from pettingzoo import ParallelEnv

from . import _native
from .environment import ACTION_DIM, action_space, observation_space
from .scenario import native_settings


class HerdingParallelEnv(ParallelEnv):
    """One mission with each defender an agent ``defender_i``.

    Each defender observes its own state (the 12 features of SPEC.md §8 computed on its own
    estimate θ_i of the formation, which it negotiates with its neighbours every step),
    executes its own normalised action and receives the reward of SPEC.md §7 scored with
    its own θ_i. The episode ends for every agent at once: a breach or the first surround
    terminates it, the step cap or the mission's time-out truncates it.

    Settings as for :class:`herding.HerdingEnv` (:func:`herding.scenario.native_settings`),
    without ``team``: every defender is an agent.
    """

    metadata = {"name": "herding_v0", "render_modes": ["rgb_array"], "render_fps": 10, "is_parallelizable": True}

    def __init__(self, scenario="train", render_mode=None, **settings):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not None or 'rgb_array'")
        self.render_mode = render_mode
        self._native = _native.TeamEnv(native_settings(scenario, **settings), render_mode == "rgb_array")
        self.possible_agents = [f"defender_{i}" for i in range(self._native.num_agents)]
        self.agents = []
        self._observation_space = observation_space()
        self._action_space = action_space()
        self._seed_rng = np.random.default_rng()
        self.mission_seed = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._observation_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self._action_space

    def reset(self, seed=None, options=None):
        if seed is not None:
            self._seed_rng = np.random.default_rng(seed)
        options = options or {}
        if "mission_seed" in options:
            self.mission_seed = int(options["mission_seed"])
        else:
            self.mission_seed = int(self._seed_rng.integers(0, 2**63))
        states = self._native.reset(self.mission_seed)
        self.agents = list(self.possible_agents)
        observations = {agent: states[i] for i, agent in enumerate(self.agents)}
        infos = {agent: {"mission_seed": self.mission_seed} for agent in self.agents}
        return observations, infos

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset()")
        joint = np.zeros((len(self.possible_agents), ACTION_DIM), dtype=np.float32)
        for i, agent in enumerate(self.possible_agents):
            if agent in actions:
                joint[i] = np.clip(np.asarray(actions[agent], dtype=np.float32).reshape(ACTION_DIM), -1.0, 1.0)
        states, rewards, terminated, truncated, info = self._native.step(joint)
        agents = self.agents
        observations = {agent: states[i] for i, agent in enumerate(agents)}
        reward_of = {agent: float(rewards[i]) for i, agent in enumerate(agents)}
        terminations = {agent: bool(terminated) for agent in agents}
        truncations = {agent: bool(truncated) for agent in agents}
        infos = {agent: dict(info) for agent in agents}
        if terminated or truncated:
            self.agents = []
        return observations, reward_of, terminations, truncations, infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._native.render()

    def close(self):
        pass
