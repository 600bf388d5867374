"""Any task as a PettingZoo AEC environment: PettingZoo's own API and seed tests, on the puzzle,
the team variant and a scenario file's task, and episodes that agree with the paper's task
(Table 3, Eq. 12)."""

from __future__ import annotations

import warnings

import pytest

pytest.importorskip("pettingzoo", reason="pettingzoo is needed for the AEC environment")

from pettingzoo.test import api_test, seed_test  # noqa: E402

from hrcopt.core import MetricSet, WeightedReward  # noqa: E402
from hrcopt.errors import InvalidGameError  # noqa: E402
from hrcopt.tasks.assembly import HUMAN_ACTIONS, HumanModel  # noqa: E402
from hrcopt.interop.pettingzoo_env import TaskEnv  # noqa: E402
from hrcopt.scenario import ComparisonRule, Case, Condition, Term  # noqa: E402
from hrcopt.tasks.assembly import ROBOT_ACTIONS, AssemblyTask, AssemblyTeamTask, Durations, robot  # noqa: E402

TABLE3 = Durations((20, 0, 20), (60, 20, 60))


@pytest.mark.parametrize("make", [
    lambda: TaskEnv(AssemblyTask(Durations(), 3)),
    lambda: TaskEnv(AssemblyTask(Durations(), 3), humans={"human": HumanModel(0.5, 0.3)}),
    lambda: TaskEnv(AssemblyTask(Durations(), 4), reward="C2"),
    lambda: TaskEnv(AssemblyTask(Durations(), 3), humans={"human": HumanModel(0.8, 0.1)}, reward="C3"),
    lambda: TaskEnv(AssemblyTeamTask(Durations((20, 0, 20), (60, 0, 60)), 3, "deferred"), humans={"human1": HumanModel(0.5, 0.3)}),
])
def test_pettingzoo_api_test(make):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # PettingZoo's style advice (agent names, space types)
        api_test(make(), num_cycles=300)


@pytest.mark.parametrize("make", [
    lambda s: TaskEnv(s.task),
    lambda s: TaskEnv(s.task, humans=s.task.behaviour),
    lambda s: TaskEnv(s.task, humans=s.task.behaviour, reward="C3"),
])
def test_pettingzoo_api_test_on_a_scenario_files_task(make):
    """The multi-turn task of a scenario file (assembly_c3.toml, its own metric set C3 reading
    Eq. 15 from the file's behaviour) passes PettingZoo's own API test."""
    from hrcopt.scenario import load_scenario

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(make(load_scenario("assembly_c3").with_units(3)), num_cycles=300)


def test_a_scenario_task_by_name_from_the_registry():
    from hrcopt.scenario import load_scenario
    from hrcopt.tasks import get_task

    load_scenario("assembly_team")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        task = get_task("team-assembly", units=2)
        api_test(TaskEnv(task, humans={"human1": task.behaviour["human1"]}, reward="C2"), num_cycles=200)


def test_pettingzoo_seed_test():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seed_test(lambda: TaskEnv(AssemblyTask(Durations(), 3), humans={"human": HumanModel(0.4, 0.4)}), num_cycles=200)


def play(env: TaskEnv, human_actions: list[str], reactions: dict[str, str]) -> dict:
    env.reset(seed=0)
    humans = iter(human_actions)
    returns = {a: 0.0 for a in env.agents}
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        returns[agent] += reward
        if terminated or truncated:
            env.step(None)
            continue
        assert obs["action_mask"].sum() >= 1
        if agent == "human":
            env.step(HUMAN_ACTIONS.index(next(humans)))
        else:
            seen = env.table.turns[obs["observation"]].actions[0]
            env.step(ROBOT_ACTIONS.index(reactions[seen]))
    return {"returns": returns, "time": env.time}


@pytest.mark.parametrize("case, seconds", [("C1", 160.0), ("C2", 140.0)])
def test_table3_episode(case, seconds):
    """Table 3, scenario b, g, g of puzzle two: 160 s under C1, 140 s under C2; with the time
    reward the return of every agent is minus the time to completion."""
    env = TaskEnv(AssemblyTask(TABLE3, 2))
    out = play(env, ["b", "g", "g"], robot(case, TABLE3).reactions)
    assert out["time"] == seconds
    assert out["returns"] == {"human": -seconds, "robot": -seconds}


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_metric_reward_is_eq12_utility_and_its_argmax_the_paper_reaction(case):
    d = Durations((20, 0, 20), (60, 0, 60))
    env = TaskEnv(AssemblyTask(d, 3, "deferred"), reward=case)
    agent = robot(case, d)
    for h in HUMAN_ACTIONS:
        rewards = {}
        for r in ROBOT_ACTIONS:
            env.reset()
            env.step(HUMAN_ACTIONS.index(h))
            env.step(ROBOT_ACTIONS.index(r))
            rewards[r] = env.rewards["robot"]
        assert rewards == pytest.approx(agent.decide(h).utilities)
        assert max(rewards, key=rewards.get) == agent.reactions[h]


def test_simulated_human_uses_the_seed():
    def episode(seed):
        env = TaskEnv(AssemblyTask(Durations(), 3), humans={"human": HumanModel(0.5, 0.2)})
        env.reset(seed=seed)
        trace = []
        for _ in env.agent_iter():
            obs, _, terminated, truncated, _ = env.last()
            trace.append(int(obs["observation"]))
            env.step(None if terminated or truncated else int(obs["action_mask"].argmax()))
        return trace

    assert episode(3) == episode(3)
    assert any(episode(s) != episode(3) for s in range(4, 10))


def test_truncation_and_bad_input():
    env = TaskEnv(AssemblyTask(Durations(), 3), max_iterations=2)
    env.reset()
    for _ in range(4):
        env.step(1)  # everyone waits
    assert all(env.truncations.values())
    env = TaskEnv(AssemblyTask(Durations(), 3))
    env.reset()
    with pytest.raises(InvalidGameError, match="integer in 0..2"):
        env.step(7)
    env.step(2)  # the human errs: with immediate corrections the robot may only correct
    with pytest.raises(InvalidGameError, match="not legal now"):
        env.step(0)
    with pytest.raises(InvalidGameError, match="reads t_C1, t_C2"):
        TaskEnv(AssemblyTask(Durations(), 3), reward="C3")
    obs = env.observe("robot")
    assert env.observation_space("robot").contains(obs)


def test_a_metric_set_naming_actions_the_task_does_not_have_is_refused():
    rule = ComparisonRule((Case(-1.0, (Condition(Term("a", "previous"), "==", Term("literal", value="drop")),)),))
    metrics = MetricSet("kitting-rule", (WeightedReward(("effort",), rule),))
    with pytest.raises(InvalidGameError, match="names the action 'drop'"):
        TaskEnv(AssemblyTask(Durations(), 3), reward=metrics)


def test_a_reward_named_is_always_a_metric_set():
    """Without ``reward`` the agents share minus the time; a name is a metric set's, whatever it is
    (no name stands for the time reward)."""
    from hrcopt.errors import UnknownNameError

    env = TaskEnv(AssemblyTask(Durations(), 2))
    assert env.metrics is None
    with pytest.raises(UnknownNameError, match="unknown metric set 'time'"):
        TaskEnv(AssemblyTask(Durations(), 2), reward="time")
