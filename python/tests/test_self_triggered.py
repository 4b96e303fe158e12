"""The self-triggered view: Gymnasium's checker, segments as the engine runs them (the
counter task echoes the tick context it is given), and small numpy agents that learn
durations through it."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import gpstps


@pytest.mark.parametrize(
    "name,settings,flat",
    [("crane", {}, False), ("crane", {"setting": 2}, True), ("Pendulum-v1", {}, False), ("grid-beacon", {}, True)],
)
def test_check_env(name: str, settings: dict, flat: bool) -> None:
    env = gpstps.SelfTriggered(gpstps.make(name, **settings), tau_max=4, flat=flat)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Advice, not a defect: Gymnasium's own Pendulum-v1 (actions in [-2, 2]) gets it too.
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        check_env(env, skip_render_check=True)


def test_spaces() -> None:
    env = gpstps.SelfTriggered(gpstps.make("crane"), tau_max=6)
    assert env.action_space == spaces.Tuple((spaces.Discrete(2), spaces.Discrete(6, start=1)))
    flat = gpstps.SelfTriggered(gpstps.make("crane"), tau_max=6, flat=True)
    assert flat.action_space == spaces.Discrete(12)
    assert flat.split(0) == (0, 1) and flat.split(5) == (0, 6) and flat.split(6) == (1, 1)
    assert gpstps.SelfTriggered(gym.make("gpstps/crane"), tau_max=3).tau_max == 3


def test_a_step_is_a_segment_of_the_engine() -> None:
    # counter: obs = [tick, starts_segment, remaining, segment_duration, action] of the last tick.
    env = gpstps.SelfTriggered(gpstps.make("counter", terminate_after=10, actions=3), tau_max=4)
    env.reset(seed=0)
    tick = 0
    for decision, (strategy, duration) in enumerate([(2, 3), (0, 1), (1, 4), (2, 4)], start=1):
        obs, reward, terminated, truncated, info = env.step((strategy, duration))
        ran = min(duration, 10 - tick)
        tick += ran
        assert info == {"ticks": ran, "duration": duration, "decisions": decision, "episode_ticks": tick}
        assert reward == float(ran)
        expected_remaining = duration - ran + 1
        np.testing.assert_array_equal(
            obs, [tick - 1, 1.0 if ran == 1 else 0.0, expected_remaining, duration, strategy]
        )
        if terminated:
            break
    assert terminated and not truncated and tick == 10
    with pytest.raises(gpstps.GpstpsError, match="has ended"):
        env.step((0, 1))


def test_durations_outside_the_range_are_refused() -> None:
    env = gpstps.SelfTriggered(gpstps.make("crane"), tau_max=6)
    env.reset(seed=0)
    for duration in [0, 7, -1]:
        with pytest.raises(ValueError, match="outside 1..=6"):
            env.step((0, duration))
    with pytest.raises(ValueError, match="not a pair"):
        env.step(3)
    with pytest.raises(ValueError):
        gpstps.SelfTriggered(gpstps.make("crane"), tau_max=0)
    with pytest.raises(ValueError, match="discrete task"):
        gpstps.SelfTriggered(gpstps.make("Pendulum-v1"), tau_max=3, flat=True)
    with pytest.raises(TypeError, match="gpstps environment"):
        gpstps.SelfTriggered(gym.make("CartPole-v1").unwrapped, tau_max=3)
    with pytest.raises(TypeError, match="TimeLimit"):
        gpstps.SelfTriggered(gym.wrappers.TimeLimit(gpstps.make("crane"), 10), tau_max=3)


def threshold_rule(obs: np.ndarray, grasp: int, threshold: float) -> tuple:
    """The crane's threshold rule (docs/tasks.md): grasp `grasp` ticks while the weight is
    below `threshold`, else scatter for ceil(weight) ticks (clipped to 1..=6)."""
    s = float(obs[0])
    if s < threshold:
        return 0, grasp
    return 1, int(min(6, max(1, np.ceil(s))))


def mean_return(env: gpstps.SelfTriggered, rule, seeds: range) -> float:
    total = 0.0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(rule(obs))
            total += reward
            done = terminated or truncated
    return total / len(seeds)


def test_reference_rules_reach_their_figures() -> None:
    # docs/tasks.md, setting 1, over 100,000 episodes: 2.19 for the threshold rule with grasp 1
    # and threshold 2.25; 0.30 at best for one fixed duration for both actions.
    env = gpstps.SelfTriggered(gpstps.make("crane", setting=1), tau_max=6)
    seeds = range(3000)
    best = mean_return(env, lambda o: threshold_rule(o, 1, 2.25), seeds)
    assert abs(best - 2.19) < 0.1, best
    for d in range(1, 7):
        fixed = mean_return(env, lambda o: (0 if o[0] < 2.25 else 1, d), seeds)
        assert fixed < 0.4, (d, fixed)


def table_return(env: gpstps.SelfTriggered, table: np.ndarray, bins: np.ndarray, durations: int, seeds: range) -> float:
    """Mean return of the deterministic table policy: per bin of the observed weight, one
    (strategy, duration) pair `k` (strategy `k // durations`, duration `k % durations + 1`)."""

    def rule(obs):
        k = int(table[int(np.searchsorted(bins, obs[0]))])
        return k // durations, k % durations + 1

    return mean_return(env, rule, seeds)


def cross_entropy(env: gpstps.SelfTriggered, bins: np.ndarray, durations: int, rng: np.random.Generator) -> np.ndarray:
    """A cross-entropy agent in numpy: a categorical distribution per bin of the observed
    weight over (strategy, duration) pairs, durations 1..`durations`; each iteration samples
    30 table policies, scores them on the same 10 episodes and moves towards the best 6.
    Returns the most probable table."""
    n = 2 * durations
    probabilities = np.full((len(bins) + 1, n), 1.0 / n)
    for iteration in range(12):
        seeds = range(iteration * 10, (iteration + 1) * 10)
        tables = [np.array([rng.choice(n, p=row) for row in probabilities]) for _ in range(30)]
        scores = [table_return(env, t, bins, durations, seeds) for t in tables]
        counts = np.full_like(probabilities, 0.1)
        for i in np.argsort(scores)[::-1][:6]:
            counts[np.arange(len(bins) + 1), tables[i]] += 1.0
        probabilities = 0.3 * probabilities + 0.7 * counts / counts.sum(axis=1, keepdims=True)
    return probabilities.argmax(axis=1)


def test_a_numpy_agent_learns_durations() -> None:
    # The same agent learning (strategy, duration) in 1..6 beats itself restricted to
    # duration 1 on fresh episodes (seeds beyond those it trained on).
    env = gpstps.SelfTriggered(gpstps.make("crane", setting=2), tau_max=6)
    bins = np.array([0.5, 1.5, 2.5, 3.5, 4.5, 5.5])
    fresh = range(100_000, 101_000)
    learned = cross_entropy(env, bins, 6, np.random.default_rng(0))
    one_tick = cross_entropy(env, bins, 1, np.random.default_rng(0))
    with_durations = table_return(env, learned, bins, 6, fresh)
    duration_one = table_return(env, one_tick, bins, 1, fresh)
    assert with_durations > duration_one + 0.5, (with_durations, duration_one)


def test_decision_cost_is_charged_once_a_segment() -> None:
    # decision_cost lowers the reward of every tick that opens a segment: through the gate,
    # an episode's return is the task's less cost times its decisions.
    bare = gpstps.SelfTriggered(gpstps.make("crane", setting=2), tau_max=6)
    priced = gpstps.SelfTriggered(gpstps.make("decision_cost", cost=0.25, inner={"type": "crane", "setting": 2}), tau_max=6)
    for seed in range(50):
        returns = []
        for env in (bare, priced):
            obs, _ = env.reset(seed=seed)
            total, done = 0.0, False
            while not done:
                obs, reward, terminated, truncated, info = env.step(threshold_rule(obs, 2, 0.5))
                total += reward
                done = terminated or truncated
            returns.append((total, info["decisions"]))
        (task_return, decisions), (priced_return, priced_decisions) = returns
        assert decisions == priced_decisions
        assert priced_return == pytest.approx(task_return - 0.25 * decisions, abs=1e-12)
