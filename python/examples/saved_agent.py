"""A saved agent acting in Python, and a results folder as numpy arrays.
Run after a run, e.g. `cargo run --release -- run experiments/crane-setting1.toml`:
    python python/examples/saved_agent.py results/crane-setting1"""

import sys
from pathlib import Path

import gpstps

folder = Path(sys.argv[1] if len(sys.argv) > 1 else "results/crane-setting1")
agent = gpstps.load(folder / "policies" / "gpstps-seed0.json")
print(agent)

# Its run's evaluation, exactly (`stps eval` prints the same numbers).
print(agent.evaluate())

# Acting in a control loop of our own: each decision held for its duration.
env = gpstps.SelfTriggered(gpstps.make("crane", setting=1), tau_max=agent.tau_max)
obs, _ = env.reset(seed=123)
done = False
while not done:
    action, duration = agent.act(obs, mode="greedy")
    obs, reward, terminated, truncated, info = env.step((action, duration))
    print(f"weight {obs[0]:5.2f}: {env.task.unwrapped.action_names[action]} for {duration} ticks")
    done = terminated or truncated

res = gpstps.results(folder)
greedy = res["eval"][res["eval"]["mode"] == "greedy"]
print("greedy final returns per seed:", greedy["mean_return"])
