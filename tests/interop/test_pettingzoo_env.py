"""The assembly task as a PettingZoo AEC environment: PettingZoo's own API and seed tests, and
episodes that agree with the paper's task (Table 3, Eq. 12)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo", reason="pettingzoo is needed for the AEC environment")

from pettingzoo.test import api_test, seed_test  # noqa: E402

from hrcopt.errors import InvalidGameError  # noqa: E402
from hrcopt.humans import HUMAN_ACTIONS, HumanModel  # noqa: E402
from hrcopt.interop.pettingzoo_env import AssemblyEnv  # noqa: E402
from hrcopt.tasks.assembly import ROBOT_ACTIONS, Durations, robot  # noqa: E402

TABLE3 = Durations((20, 0, 20), (60, 20, 60))


@pytest.mark.parametrize("kwargs", [
    {},
    {"human_model": HumanModel(0.5, 0.3)},
    {"reward": "C2", "cubes": 4},
    {"reward": "C3", "human_model": HumanModel(0.8, 0.1)},
])
def test_pettingzoo_api_test(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # PettingZoo's style advice (agent names, space types)
        api_test(AssemblyEnv(**kwargs), num_cycles=300)


def test_pettingzoo_seed_test():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seed_test(lambda: AssemblyEnv(human_model=HumanModel(0.4, 0.4)), num_cycles=200)


def play(env: AssemblyEnv, human_actions: list[str], reactions: dict[str, str]) -> dict:
    env.reset(seed=0)
    humans = iter(human_actions)
    returns = {a: 0.0 for a in env.agents}
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        returns[agent] += reward
        if terminated or truncated:
            env.step(None)
            continue
        if agent == "human":
            env.step(HUMAN_ACTIONS.index(next(humans)))
        else:
            env.step(ROBOT_ACTIONS.index(reactions[HUMAN_ACTIONS[obs[2] - 1]]))
    return {"returns": returns, "time": env.time}


@pytest.mark.parametrize("case, seconds", [("C1", 160.0), ("C2", 140.0)])
def test_table3_episode(case, seconds):
    """Table 3, scenario b, g, g of puzzle two: 160 s under C1, 140 s under C2; with the time
    reward the return of every agent is minus the time to completion."""
    env = AssemblyEnv(cubes=2, durations=TABLE3)
    out = play(env, ["b", "g", "g"], robot(case, TABLE3).reactions)
    assert out["time"] == seconds
    assert out["returns"] == {"human": -seconds, "robot": -seconds}


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_metric_reward_is_eq12_utility_and_its_argmax_the_paper_reaction(case):
    env = AssemblyEnv(cubes=3, durations=Durations((20, 0, 20), (60, 0, 60)), reward=case)
    agent = robot(case, Durations((20, 0, 20), (60, 0, 60)))
    for h in HUMAN_ACTIONS:
        rewards = {}
        for r in ROBOT_ACTIONS:
            env.reset()
            env.step(HUMAN_ACTIONS.index(h))
            if env.board.complete:
                continue
            env.step(ROBOT_ACTIONS.index(r))
            rewards[r] = env.rewards["robot"]
        assert rewards == pytest.approx(agent.decide(h).utilities)
        assert max(rewards, key=rewards.get) == agent.reactions[h]


def test_simulated_human_uses_the_seed():
    def episode(seed):
        env = AssemblyEnv(cubes=3, human_model=HumanModel(0.5, 0.2))
        env.reset(seed=seed)
        trace = []
        for agent in env.agent_iter():
            obs, _, terminated, truncated, _ = env.last()
            trace.append(tuple(obs))
            env.step(None if terminated or truncated else 0)
        return trace

    assert episode(3) == episode(3)
    assert any(episode(s) != episode(3) for s in range(4, 10))


def test_truncation_and_bad_input():
    env = AssemblyEnv(cubes=3, max_iterations=2)
    env.reset()
    for _ in range(4):
        env.step(1)  # everyone waits
    assert all(env.truncations.values())
    env = AssemblyEnv()
    env.reset()
    with pytest.raises(InvalidGameError, match="action must be 0, 1 or 2"):
        env.step(7)
    with pytest.raises(InvalidGameError):
        AssemblyEnv(cubes=0)
    with pytest.raises(InvalidGameError, match="C3 needs the human model"):
        AssemblyEnv(reward="C3")
    obs = env.observe("robot")
    assert obs.dtype == np.int64 and env.observation_space("robot").contains(obs)
