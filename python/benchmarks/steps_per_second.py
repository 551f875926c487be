"""Environment steps per second: ours (single Gymnasium env, vectorised env) and, when a
checkout of the authors' code is given, the authors' Python environment on the same machine.

    python python/benchmarks/steps_per_second.py                      # ours only
    python python/benchmarks/steps_per_second.py --authors DIR        # beside the authors'

DIR is a checkout of github.com/WZZ-Wangzhaozong/formation_decision_herding (nothing of it
is part of this repository). Their environment imports torch only to wrap the state in a
tensor; when torch is not installed a stand-in that returns a numpy array is used, so what
is timed is their physics, state and reward: `update(a)`, `global_trans_to_local()` and
`situation_calculation()`, one environment step as their training loop takes it. Their
scene modes 'ablation' (8 + 3) and '50vs20' set no attacker limits: those of their mode
'30' (1.5 m/s, 10 m/s^2) are used.
"""

import argparse
import importlib.util
import json
import sys
import time
import types

import numpy as np

import herding

SCENARIOS = {"8+3": ("train", "ablation"), "50+20": ("scale-50v20", "50vs20")}


def ours_vector(scenario, num_envs, threads, seconds):
    env = herding.VecHerdingEnv(num_envs, scenario=scenario, threads=threads)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, num_envs, 5)).astype(np.float32)
    for k in range(20):
        env.step(actions[k % 64])
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for k in range(16):
            env.step(actions[k])
        steps += 16 * num_envs
    return steps / (time.perf_counter() - start)


def ours_single(scenario, seconds):
    env = herding.HerdingEnv(scenario=scenario)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, 5)).astype(np.float32)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(actions[steps % 64])
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


class _Tensor(np.ndarray):
    """What the torch stand-in's `tensor` returns: an array that can be moved `to` a device."""

    def to(self, device):
        return self


def load_authors(folder, mode):
    """Their `Herding_Env_1108` module with `Scene_para.mode` set to `mode`."""
    sys.path.insert(0, folder)
    if "torch" not in sys.modules and importlib.util.find_spec("torch") is None:
        stand_in = types.ModuleType("torch")
        stand_in.tensor = lambda values, **_: np.asarray(values, dtype=np.float32).view(_Tensor)
        stand_in.float32 = np.float32
        stand_in.device = lambda name: name
        stand_in.cuda = types.SimpleNamespace(is_available=lambda: False)
        sys.modules["torch"] = stand_in
    source = open(f"{folder}/Scene_para.py", encoding="utf-8").read()
    # Their scene modes ('ablation', '50vs20') set no attacker speed limits; the limits of
    # their training mode '30' (1.5 m/s, 10 m/s^2) stand in, set before the mode's own lines.
    source = source.replace("mode = '30'", f"mode = '{mode}'\nmax_va = 1.5\nmax_ua = 10.0", 1)
    scene = types.ModuleType("Scene_para")
    scene.__file__ = f"{folder}/Scene_para.py"
    exec(compile(source, scene.__file__, "exec"), scene.__dict__)
    sys.modules["Scene_para"] = scene
    spec = importlib.util.spec_from_file_location("Herding_Env_1108", f"{folder}/Herding_Env_1108.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module, scene


def authors_single(folder, mode, seconds):
    module, sp = load_authors(folder, mode)
    attacker = sp.rAttswm, sp.r_ad_s_down, sp.r_ad_a_down, sp.r_aa_s_down, 2 * sp.r_aa_s_down, sp.k_ad, sp.k_ap, sp.k_aa
    defender = sp.rString, sp.r_safe, sp.r_avoid, sp.k_p, sp.k_av, sp.k_v2u
    env = module.herding_env(
        (sp.max_vd, sp.max_ud, sp.alpha_bound, sp.dff_num, defender), (sp.max_va, sp.max_ua, sp.att_num, attacker)
    )
    env.reset()
    rng = np.random.default_rng(0)
    low, high = sp.action_bound[:, 0], sp.action_bound[:, 1]
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        env.global_trans_to_local()
        env.update(rng.uniform(low, high))
        env.situation_calculation()
        env.global_trans_to_local()
        steps += 1
        if env.done:
            env.reset()
    del sys.modules["Scene_para"]
    sys.path.remove(folder)
    return steps / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--authors", help="a checkout of the authors' code, to time their environment too")
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement (3 s)")
    parser.add_argument("--num-envs", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    rows = []
    for team, (scenario, mode) in SCENARIOS.items():
        rows.append({"team": team, "env": "herding.HerdingEnv (one, Gymnasium API)", "steps_per_s": ours_single(scenario, args.seconds)})
        for threads in (1, 2):
            for n in args.num_envs:
                rate = ours_vector(scenario, n, threads, args.seconds)
                rows.append({"team": team, "env": f"herding.VecHerdingEnv({n}, threads={threads})", "steps_per_s": rate})
        if args.authors:
            rate = authors_single(args.authors, mode, args.seconds)
            rows.append({"team": team, "env": "authors' herding_env (one)", "steps_per_s": rate})
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'team':<6} {'environment':<46} {'steps/s':>12} {'us/step':>10}")
    for row in rows:
        rate = row["steps_per_s"]
        print(f"{row['team']:<6} {row['env']:<46} {rate:>12,.0f} {1e6 / rate:>10.2f}")


if __name__ == "__main__":
    main()
