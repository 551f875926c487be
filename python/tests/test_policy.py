"""Policies both ways: the shipped actor in Python, Python weights back to `herd --model`."""

import json
import os
import subprocess

import numpy as np
import pytest

import herding


def test_the_shipped_policy_acts_on_one_state_or_a_batch():
    policy = herding.Policy.load()
    states = np.random.default_rng(0).uniform(-1, 1, (7, 12)).astype(np.float32)
    batch = policy.act(states)
    assert batch.shape == (7, 5) and np.all(np.abs(batch) <= 1.0)
    np.testing.assert_array_equal(policy.act(states[3]), batch[3])
    meta = policy.metadata
    assert meta["team_size"] == 8 and len(meta["state_bounds"]) == 12 and len(meta["action_scale"]) == 5


def test_the_weights_compute_the_actions_in_numpy():
    policy = herding.Policy.load()
    (w1, b1), (w2, b2), (w3, b3) = policy.weights()
    assert w1.shape == (12, 128) and w3.shape == (128, 5)
    states = np.random.default_rng(1).uniform(-1, 1, (5, 12)).astype(np.float32)
    hidden = np.maximum(np.maximum(states @ w1 + b1, 0) @ w2 + b2, 0)
    np.testing.assert_allclose(np.tanh(hidden @ w3 + b3), policy.act(states), atol=1e-5)


def test_saved_weights_load_back_identically(tmp_path):
    rng = np.random.default_rng(2)
    layers = [
        (rng.normal(0, 0.3, (12, 32)), rng.normal(0, 0.1, 32)),
        (rng.normal(0, 0.2, (32, 32)), rng.normal(0, 0.1, 32)),
        (rng.normal(0, 0.2, (32, 5)), rng.normal(0, 0.1, 5)),
    ]
    folder = herding.save_policy(tmp_path / "mine", layers, seed=7, notes="trained in numpy", team_size=8)
    loaded = herding.Policy.load(folder)
    assert loaded.metadata["seed"] == 7 and loaded.metadata["network"]["hidden"] == 32
    for (w, b), (w2, b2) in zip(layers, loaded.weights()):
        np.testing.assert_array_equal(np.float32(w), w2)
        np.testing.assert_array_equal(np.float32(b), b2)
    meta = json.loads((tmp_path / "mine" / "metadata.json").read_text())
    assert meta["git_revision"] == "python"


def test_a_policy_saved_in_python_runs_in_herd(tmp_path):
    herd = os.environ.get("HERD_BIN")
    if not herd:
        pytest.skip("HERD_BIN names the herd binary (.ci/run sets it)")
    folder = herding.save_policy(tmp_path / "shipped-copy", herding.Policy.load().weights(), notes="copy")
    ours = subprocess.run(
        [herd, "eval", "--trials", "4", "--seed", "3", "--model", str(folder), "--json"],
        capture_output=True, text=True, check=True,
    )
    shipped = subprocess.run([herd, "eval", "--trials", "4", "--seed", "3", "--json"], capture_output=True, text=True, check=True)
    keys = ["delivered", "mean_steps", "median_time_to_surround_s", "min_defender_distance"]
    facts = lambda out: [json.loads(out)[k] for k in keys]
    assert facts(ours.stdout) == facts(shipped.stdout), "the copy decides exactly like the shipped policy"


@pytest.mark.parametrize(
    "layers, message",
    [
        ([(np.zeros((12, 8)), np.zeros(8))], "3 layers"),
        ([(np.zeros((12, 8)), np.zeros(8)), (np.zeros((9, 8)), np.zeros(8)), (np.zeros((8, 5)), np.zeros(5))], "layer 0"),
        ([(np.zeros((12, 8)), np.zeros(8)), (np.zeros((8, 8)), np.zeros(7)), (np.zeros((8, 5)), np.zeros(5))], "layer 1"),
        ([(np.zeros((12, 8)), np.zeros(8)), (np.full((8, 8), np.nan), np.zeros(8)), (np.zeros((8, 5)), np.zeros(5))], "finite"),
        ([(np.zeros((10, 8)), np.zeros(8)), (np.zeros((8, 8)), np.zeros(8)), (np.zeros((8, 5)), np.zeros(5))], "state"),
    ],
)
def test_bad_weights_are_refused(tmp_path, layers, message):
    with pytest.raises(ValueError, match=message):
        herding.save_policy(tmp_path / "bad", layers)


def test_a_missing_or_corrupt_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="metadata.json"):
        herding.Policy.load(tmp_path / "nothing")
    folder = herding.save_policy(tmp_path / "p", herding.Policy.load().weights())
    (folder / "actor.bpk").write_bytes(b"not a burnpack")
    with pytest.raises(ValueError, match="actor.bpk"):
        herding.Policy.load(folder)
