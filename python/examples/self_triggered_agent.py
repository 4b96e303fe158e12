"""The self-triggered view for any agent: one action is (strategy, duration), one step a
segment run by the Rust engine's gate. A hand-made threshold rule on the crane, then the same
rule with every duration 1. Run: python python/examples/self_triggered_agent.py"""

import numpy as np

import gpstps

env = gpstps.SelfTriggered(gpstps.make("crane", setting=1), tau_max=6)


def threshold_rule(obs):
    # Grasp one tick while the weight is below 2.25, then scatter for about the weight in ticks.
    s = float(obs[0])
    return (0, 1) if s < 2.25 else (1, int(min(6, max(1, np.ceil(s)))))


def evaluate(rule, episodes=2000):
    returns, decisions = [], []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(rule(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
        decisions.append(info["decisions"])
    return np.mean(returns), np.mean(decisions)


for label, rule in [
    ("threshold rule", threshold_rule),
    ("every duration 1", lambda obs: (threshold_rule(obs)[0], 1)),
]:
    mean_return, mean_decisions = evaluate(rule)
    print(f"{label:18} return {mean_return + 0.0:.3f}, decisions per episode {mean_decisions:.1f}")
