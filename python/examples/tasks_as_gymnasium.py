"""Every gpstps task as a Gymnasium environment: list them, make two, step one with random
actions. Run: python python/examples/tasks_as_gymnasium.py"""

import gymnasium as gym

import gpstps

for name, description, builds_alone in gpstps.envs():
    print(f"{name:26} {'' if builds_alone else '(wrapper: needs settings) '}{description}")

env = gym.make("gpstps/crane", setting=2)
weak = gpstps.make("observation_noise", std=0.3, inner={"type": "crane", "setting": 2})
for task in (env, weak):
    obs, info = task.reset(seed=0)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = task.step(task.action_space.sample())
        total += reward
        done = terminated or truncated
    print(f"{task.unwrapped.describe()}: random actions, return {total + 0.0:.3f}")
