"""Scenario overrides from Python values: the ``--set key.path=value`` of ``herd``."""

import math


def _toml_value(key, value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"override {key}: {value!r} is not a finite number")
        return repr(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{escaped}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(key, v) for v in value) + "]"
    raise ValueError(f"override {key}: cannot write a {type(value).__name__} as a TOML value")


def override_strings(overrides=None, **keywords):
    """``key.path=value`` strings for the scenario loader.

    ``overrides`` maps dotted keys to values (``{"model.sensing.kalman": False}``); keyword
    arguments use ``__`` for the dots (``defenders__count=10``). Strings are quoted, booleans
    and numbers written as TOML.
    """
    pairs = dict(overrides or {})
    for name, value in keywords.items():
        pairs[name.replace("__", ".")] = value
    return [f"{key}={_toml_value(key, value)}" for key, value in pairs.items()]


def native_settings(
    scenario="train",
    *,
    reward="state-dependent",
    init=None,
    team="same",
    step_cap=1000,
    fixed_hidden_episodes=0,
    overrides=None,
    **keywords,
):
    """The settings every environment class hands to Rust, checked and typed.

    scenario:
        A builtin scenario name (``herding.scenario_names()``) or a TOML file.
    reward:
        ``"state-dependent"`` (the paper's), ``"static"`` (static weights) or ``"distance-kept"``.
    init:
        ``"front"``, ``"behind"``, ``"mixed"`` or ``None`` (the scenario's).
    team:
        ``"same"``: every defender executes the action on its own estimate; ``"shipped"`` (or
        a checkpoint folder): each defender adds the agent's deviation to that policy's own
        action, as ``herd train`` does.
    step_cap:
        Steps after which an episode is truncated (1000, as in training).
    fixed_hidden_episodes:
        Episodes with the fixed attacker parameters before they are drawn (0: always drawn).
    overrides, **keywords:
        Scenario overrides, ``{"model.sensing.kalman": False}`` or ``defenders__count=10``.
    """
    return {
        "scenario": str(scenario),
        "overrides": override_strings(overrides, **keywords),
        "reward": str(reward),
        "init": None if init is None else str(init),
        "team": str(team),
        "step_cap": int(step_cap),
        "fixed_hidden_episodes": int(fixed_hidden_episodes),
    }
