"""herding: defender robots herding a faster attacking swarm, stepped in Rust.

The environments of the Rust workspace (``herding``, ``herding-policy``) for Python:

- :class:`HerdingEnv`: a Gymnasium environment, one mission, one action for the team;
- :class:`VecHerdingEnv`: a Gymnasium vector environment, many missions stepped in Rust
  across threads with automatic reset;
- :class:`HerdingParallelEnv`: a PettingZoo ``ParallelEnv``, one agent per defender, each
  with its own estimate and negotiation;
- :class:`Policy`: the shipped policy (or any checkpoint folder), and :func:`save_policy` to
  write weights trained in Python as a checkpoint ``herd --model`` loads.

States are the 12 normalised features of SPEC.md §8 (``float32`` in [-1, 1]); actions the
five normalised formation rates of SPEC.md §5 (``float32`` in [-1, 1]); rewards SPEC.md §7.
"""

import gymnasium as _gymnasium

from ._native import ACTION_DIM, STATE_DIM, scenario_names, scenario_text
from .environment import HerdingEnv
from .policy import Policy, save_policy
from .scenario import override_strings
from .vector import VecHerdingEnv

__all__ = [
    "ACTION_DIM",
    "STATE_DIM",
    "HerdingEnv",
    "HerdingParallelEnv",
    "Policy",
    "VecHerdingEnv",
    "override_strings",
    "save_policy",
    "scenario_names",
    "scenario_text",
]


# gymnasium.make("herding/Herding-v0", **kwargs)
if "herding/Herding-v0" not in _gymnasium.registry:
    _gymnasium.register(id="herding/Herding-v0", entry_point="herding.environment:HerdingEnv")


def __getattr__(name):
    # PettingZoo is an optional dependency: import it only when the parallel env is asked for.
    if name == "HerdingParallelEnv":
        from .parallel import HerdingParallelEnv

        return HerdingParallelEnv
    raise AttributeError(f"module 'herding' has no attribute {name!r}")
