"""Trained policies both ways: the shipped (or any checkpoint's) actor in Python, and weights
trained in Python written as a checkpoint folder that ``herd --model`` loads.

The exchange format is the checkpoint folder of the Rust crate ``herding-policy``::

    <folder>/metadata.json   bounds, team size, reward, seed, command line (JSON)
    <folder>/actor.bpk       the actor's weights (a burn "burnpack" file)

Python never writes ``actor.bpk`` itself: :func:`save_policy` hands the numbers to Rust,
which writes the folder with the same code ``herd train`` uses. The numbers are the three
dense layers of the actor ``12-H-H-5`` (ReLU, ReLU, tanh; SPEC.md §8), input first, each a
pair ``(W, b)`` with ``W`` of shape ``[d_in, d_out]`` and ``y = x @ W + b``. A torch
``nn.Linear`` stores ``weight`` as ``[d_out, d_in]``: pass ``layer.weight.T``.
"""

import json
import os
import pathlib

import numpy as np

from . import _native
from .environment import STATE_DIM


class Policy:
    """A trained actor: normalised states in, normalised actions in [-1, 1] out."""

    def __init__(self, native):
        self._native = native

    @classmethod
    def load(cls, path=None):
        """The checkpoint folder ``path``, or the shipped policy when ``None``."""
        return cls(_native.Policy.load(None if path is None else os.fspath(path)))

    def act(self, state):
        """π(s) for one state ``[12]`` (gives ``[5]``) or a batch ``[B, 12]`` (gives ``[B, 5]``)."""
        states = np.asarray(state, dtype=np.float32)
        single = states.ndim == 1
        batch = np.ascontiguousarray(states.reshape(-1, STATE_DIM))
        actions = self._native.act(batch)
        return actions[0] if single else actions

    __call__ = act

    @property
    def metadata(self):
        """The checkpoint's metadata (state bounds, action scale, team size, reward, ...)."""
        return json.loads(self._native.metadata_json())

    @property
    def source(self):
        """The folder it was loaded from (or the shipped model's name)."""
        return self._native.source

    def weights(self):
        """The three layers, input first: ``[(W [d_in, d_out], b [d_out]), ...]`` (float32)."""
        return self._native.weights()


def save_policy(folder, weights, **metadata):
    """Writes three layers ``[(W [d_in, d_out], b [d_out]), ...]`` as a checkpoint folder.

    Keyword metadata: ``team_size`` (8), ``reward`` ("state-dependent"), ``seed`` (0),
    ``algorithm`` ("td3" or "ddpg"), ``episodes`` (0), ``command_line``, ``notes``,
    ``velocity_observation`` (True). Returns the folder; ``Policy.load(folder)`` and
    ``herd eval --model folder`` read it.
    """
    layers = [
        (np.ascontiguousarray(w, dtype=np.float32), np.ascontiguousarray(b, dtype=np.float32).reshape(-1))
        for w, b in weights
    ]
    return pathlib.Path(_native.save_policy(os.fspath(folder), layers, **metadata))
