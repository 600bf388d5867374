"""Properties of random small multi-turn scenario tasks (hypothesis): the exact evaluator's mean
equals the Monte Carlo mean within sampling error, and the optimal robot (Bellman method, Eq. 8)
is never worse than any metric set's robot."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hrcopt.errors import ScenarioError
from hrcopt.scenario import parse_scenario

GAMES = 1500
SIGMAS = 5.0  # a false alarm has probability < 1e-6 per metric set


@st.composite
def actions(draw, names: tuple[str, ...]) -> list[dict]:
    out = []
    for name in names:
        g = draw(st.sampled_from([-1, 0, 1]))
        duration = draw(st.sampled_from([5, 10, 20, 45])) if g != 0 else draw(st.sampled_from([0, 5, 10]))
        action = {"name": name, "duration": duration, "progress": g}
        if g > 0:
            action["units"] = 1
        out.append(action)
    return out


@st.composite
def effects(draw, names: tuple[str, ...], flags: list[str]) -> dict:
    out = {}
    for name in names:
        effect: dict = {}
        done = draw(st.sampled_from([-1, 0, 1, 1]))
        if done:
            effect["done"] = done
        if flags and draw(st.booleans()):
            effect[draw(st.sampled_from(["set", "clear"]))] = list(flags)
        if flags and draw(st.booleans()):  # a conditional effect: nothing happens while the flag is set
            effect["cases"] = [{"when": [{"left": "flag(f)", "op": "==", "right": 1}]}]
        if effect:
            out[name] = effect
    return out


@st.composite
def scenarios(draw):
    human_actions = ("h1", "h2", "h3")[: draw(st.integers(2, 3))]
    robot_actions = ("r1", "r2", "r3")[: draw(st.integers(2, 3))]
    flags = ["f"] if draw(st.booleans()) else []
    weights = draw(st.lists(st.integers(1, 10), min_size=len(human_actions), max_size=len(human_actions)))
    behaviour = {a: w / sum(weights) for a, w in zip(human_actions, weights)}
    behaviour[human_actions[-1]] = 1.0 - sum(behaviour[a] for a in human_actions[:-1])
    task: dict = {
        "units": draw(st.integers(1, 3)),
        "flags": flags,
        "effects": {"human": draw(effects(human_actions, flags)), "robot": draw(effects(robot_actions, flags))},
    }
    if flags and draw(st.booleans()):  # only the robot's first action while the flag is set (a fix)
        task["legal"] = {"robot": {a: [{"left": "flag(f)", "op": "==", "right": 0}] for a in robot_actions[1:]}}
    if flags and draw(st.booleans()):
        task["complete"] = [{"left": "remaining", "op": "==", "right": 0}, {"left": "flag(f)", "op": "==", "right": 0}]
    return {
        "scenario": {"name": "random", "iteration_time": 30, "method": "pief", "strategy": "spe", "metrics": "plain"},
        "agents": [{"name": "human", "kind": "human", "actions": draw(actions(human_actions))},
                   {"name": "robot", "kind": "robot", "actions": draw(actions(robot_actions))}],
        "behaviour": {"human": behaviour},
        "metric_sets": {
            "plain": {"terms": []},
            "fast": {"terms": [{"metrics": ["time_to_completion"], "rule": "faster-agent-yields"}]},
            "gentle": {"terms": [{"metrics": ["effort"], "rule": {"default": 0, "cases": [
                {"value": 1, "when": [{"left": "t(self)", "op": "<", "right": draw(st.sampled_from([10, 30]))}]}]}}]},
        },
        "task": task,
    }


def completing_robots(s) -> dict:
    """The exact evaluation of every metric set's robot that completes the task (a robot whose
    decision is illegal somewhere, or that never completes, is left out)."""
    out = {}
    for name in s.metric_sets:
        try:
            out[name] = s.evaluate([name], error_ratio=False)[name]
        except ScenarioError:
            continue
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(scenarios(), st.integers(0, 2**32 - 1))
def test_exact_mean_is_the_monte_carlo_mean_and_the_optimum_is_never_worse(document, seed):
    try:
        s = parse_scenario(document, "random.toml")
    except ScenarioError:
        assume(False)
        raise
    try:
        best = s.optimal()
    except ScenarioError:  # no robot completes the task against this human
        assume(False)
        raise
    exact = completing_robots(s)
    assume(exact)
    assume(all(e.iterations < 200 for e in exact.values()))
    played = s.simulate(list(exact), GAMES, seed)
    for name, e in exact.items():
        error = SIGMAS * e.std / np.sqrt(GAMES)
        assert abs(played[name].mean - e.mean) <= error + 1e-9 * max(1.0, e.mean), (name, played[name].mean, e.mean, e.std)
        assert best.expected_cost <= e.mean + 1e-9 * max(1.0, e.mean), (name, best.expected_cost, e.mean)
