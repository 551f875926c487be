"""Train a herding policy in Python: TD3 (Fujimoto et al. 2018) in the single-file style of
CleanRL, on `herding.VecHerdingEnv`, then save it as a checkpoint that `herd` runs.

    pip install ./python torch
    python python/examples/train_td3.py --steps 200000 --out out/python-td3
    herd eval --model out/python-td3 --trials 100          # the Rust side runs it

The actor has the shape `herd` expects (12-128-128-5, ReLU, ReLU, tanh), so its weights go
to `herding.save_policy` as they are (torch's `weight` transposed to `[d_in, d_out]`).
Not run in CI: it needs torch and minutes of training.
"""

import argparse
import pathlib
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import herding


def mlp(inputs, outputs, hidden, out_activation=None):
    layers = [nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, outputs)]
    if out_activation is not None:
        layers.append(out_activation)
    return nn.Sequential(*layers)


class Replay:
    def __init__(self, capacity, state_dim, action_dim, rng):
        self.s = np.zeros((capacity, state_dim), np.float32)
        self.a = np.zeros((capacity, action_dim), np.float32)
        self.r = np.zeros(capacity, np.float32)
        self.s2 = np.zeros((capacity, state_dim), np.float32)
        self.d = np.zeros(capacity, np.float32)
        self.capacity, self.size, self.next, self.rng = capacity, 0, 0, rng

    def add(self, s, a, r, s2, d):
        for k in range(len(s)):
            i = self.next
            self.s[i], self.a[i], self.r[i], self.s2[i], self.d[i] = s[k], a[k], r[k], s2[k], d[k]
            self.next = (i + 1) % self.capacity
            self.size = min(self.size + 1, self.capacity)

    def sample(self, batch):
        idx = self.rng.integers(0, self.size, batch)
        return [torch.as_tensor(x[idx]) for x in (self.s, self.a, self.r, self.s2, self.d)]


def evaluate(folder, missions):
    policy = herding.Policy.load(folder)
    env = herding.HerdingEnv(init="mixed")
    surrounded = 0
    for seed in range(missions):
        state, _ = env.reset(options={"mission_seed": 10_000 + seed})
        done, info = False, {}
        while not done:
            state, _, terminated, truncated, info = env.step(policy(state))
            done = terminated or truncated
        surrounded += info.get("outcome") == "surrounded"
    return surrounded / missions


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=200_000, help="environment steps in all")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="out/python-td3", help="the checkpoint folder to write")
    parser.add_argument("--warmup", type=int, default=10_000, help="random steps before learning")
    parser.add_argument("--reward-scale", type=float, default=0.01)
    args = parser.parse_args()

    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    env = herding.VecHerdingEnv(args.num_envs, init="mixed", fixed_hidden_episodes=2000)
    state_dim, action_dim = env.single_observation_space.shape[0], env.single_action_space.shape[0]
    actor = mlp(state_dim, action_dim, 128, nn.Tanh())
    actor_target = mlp(state_dim, action_dim, 128, nn.Tanh())
    critics = [mlp(state_dim + action_dim, 1, 128) for _ in range(2)]
    critic_targets = [mlp(state_dim + action_dim, 1, 128) for _ in range(2)]
    actor_target.load_state_dict(actor.state_dict())
    for critic, target in zip(critics, critic_targets):
        target.load_state_dict(critic.state_dict())
    actor_optimiser = torch.optim.Adam(actor.parameters(), lr=1e-3)
    critic_optimiser = torch.optim.Adam([p for c in critics for p in c.parameters()], lr=1e-3)
    replay = Replay(1_000_000, state_dim, action_dim, rng)

    states, _ = env.reset(seed=args.seed)
    start, updates, returns = time.time(), 0, []
    for step in range(0, args.steps, args.num_envs):
        if step < args.warmup:
            actions = rng.uniform(-1, 1, (args.num_envs, action_dim)).astype(np.float32)
        else:
            with torch.no_grad():
                actions = actor(torch.as_tensor(states)).numpy()
            actions = np.clip(actions + rng.normal(0, 0.1, actions.shape), -1, 1).astype(np.float32)
        next_states, rewards, terminated, truncated, info = env.step(actions)
        # With same-step autoreset, s' of an ended episode is in final_obs.
        stored_next = next_states.copy()
        if "final_obs" in info:
            stored_next[info["_final_obs"]] = info["final_obs"][info["_final_obs"]]
            returns.extend(info["episode"]["r"][info["_episode"]])
        replay.add(states, actions, rewards * args.reward_scale, stored_next, terminated.astype(np.float32))
        states = next_states
        if step < args.warmup:
            continue
        for _ in range(args.num_envs):  # one update per environment step
            s, a, r, s2, d = replay.sample(256)
            with torch.no_grad():
                noise = (torch.randn_like(a) * 0.2).clamp(-0.5, 0.5)
                a2 = (actor_target(s2) + noise).clamp(-1, 1)
                q2 = torch.min(*[t(torch.cat([s2, a2], 1)).squeeze(1) for t in critic_targets])
                y = r + 0.99 * (1 - d) * q2
            loss = sum(F.mse_loss(c(torch.cat([s, a], 1)).squeeze(1), y) for c in critics)
            critic_optimiser.zero_grad()
            loss.backward()
            critic_optimiser.step()
            updates += 1
            if updates % 2 == 0:
                actor_loss = -critics[0](torch.cat([s, actor(s)], 1)).mean()
                actor_optimiser.zero_grad()
                actor_loss.backward()
                actor_optimiser.step()
                with torch.no_grad():
                    for net, target in [(actor, actor_target), *zip(critics, critic_targets)]:
                        for p, tp in zip(net.parameters(), target.parameters()):
                            tp.mul_(0.995).add_(0.005 * p)
        if step % (50 * args.num_envs) == 0 and returns:
            rate = step / (time.time() - start)
            print(f"step {step:>8}  episodes {len(returns):>6}  mean return (last 20) {np.mean(returns[-20:]):9.1f}  {rate:7.0f} steps/s")

    linears = [m for m in actor if isinstance(m, nn.Linear)]
    weights = [(layer.weight.detach().numpy().T, layer.bias.detach().numpy()) for layer in linears]
    command = f"python python/examples/train_td3.py --steps {args.steps} --num-envs {args.num_envs} --seed {args.seed}"
    folder = herding.save_policy(pathlib.Path(args.out), weights, seed=args.seed, algorithm="td3",
                                 episodes=len(returns), command_line=command, notes="TD3 in torch (python/examples/train_td3.py)")
    print(f"wrote {folder}; surround rate over 50 missions: {evaluate(folder, 50):.2f}")


if __name__ == "__main__":
    main()
