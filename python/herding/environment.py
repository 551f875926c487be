"""The Gymnasium environment: one herding mission, one action for the team."""

import gymnasium as gym
import numpy as np

from . import _native
from .scenario import native_settings

STATE_DIM = _native.STATE_DIM
ACTION_DIM = _native.ACTION_DIM

# A mission's seed for the Rust world, drawn from the Gymnasium generator.
_SEED_BOUND = 2**63


def observation_space():
    """The 12 normalised state features of SPEC.md §8."""
    return gym.spaces.Box(-1.0, 1.0, shape=(STATE_DIM,), dtype=np.float32)


def action_space():
    """The 5 normalised formation rates (centre x, centre y, heading, spacing, opening)."""
    return gym.spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)


class HerdingEnv(gym.Env):
    """One mission of a scenario as a Gymnasium environment.

    ``scenario`` is a builtin scenario name (``herding.scenario_names()``) or a TOML file;
    ``render_mode`` is ``None`` or ``"rgb_array"`` (the trajectory figure of ``herd sim``);
    the other settings (reward, start, team rule, step cap, overrides such as
    ``defenders__count=10``) are those of :func:`herding.scenario.native_settings`.

    An episode is terminated by a breach or by the first surround, and truncated by the
    step cap or the mission's time-out, as in training. ``reset(seed=s)`` seeds the
    generator that draws each mission's seed; ``reset(options={"mission_seed": k})`` runs
    the mission ``herd sim --seed k`` starts from.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario="train", render_mode=None, **settings):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not None or 'rgb_array'")
        self.render_mode = render_mode
        self._native = _native.Env(native_settings(scenario, **settings), render_mode == "rgb_array")
        self.observation_space = observation_space()
        self.action_space = action_space()
        self.defenders, self.attackers = self._native.team_sizes
        self.dt = self._native.dt
        self.mission_seed = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        if "mission_seed" in options:
            self.mission_seed = int(options["mission_seed"])
        else:
            self.mission_seed = int(self.np_random.integers(0, _SEED_BOUND))
        state = self._native.reset(self.mission_seed)
        return state, {"mission_seed": self.mission_seed}

    def step(self, action):
        action = np.asarray(action, dtype=np.float32).reshape(ACTION_DIM)
        state, reward, terminated, truncated, info = self._native.step(np.clip(action, -1.0, 1.0))
        return state, float(reward), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._native.render()

    def positions(self):
        """The true positions now: (defenders ``[N, 2]``, attackers ``[M, 2]``), m."""
        return self._native.positions()
