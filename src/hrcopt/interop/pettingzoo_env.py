"""The assembly task (Sec. 5.1) as a PettingZoo AEC environment, so that robot policies can be
trained with standard reinforcement-learning tools.

The agents act in turn as in the paper: the human, then the robot (``agent_selection``
alternates). With a ``human_model`` (I1, I2) the human is the stochastic human of Sec. 5.4.1,
played inside the environment with the environment's generator (``reset(seed=...)``), and the
robot is the only agent.

* Actions: ``Discrete(3)``: the human's g, w, b and the robot's g, w, c (Eq. 10, 11), in that
  order.
* Observation of every agent: ``MultiDiscrete([cubes + 1, 2, 4])``: cubes correctly placed,
  whether a wrong cube is on the board, and the human's last action in this iteration
  (0 none, 1 g, 2 w, 3 b): the robot sees the move it reacts to.
* Rewards: ``reward="time"`` (default): every agent receives minus the duration of every
  action played, so an episode's return is minus its time to completion (Table S1, Eq. 16).
  With a :class:`~hrcopt.core.MetricSet` (C1, C2, C3 or a user's), the acting agent receives
  its utility U of Eq. 12 for the iteration's action profile under those metrics (the human's
  when it acts, computed as if the robot waited; the robot's given the human's move): a robot
  that learns to maximise it learns the paper's best response.
* The episode terminates when the puzzle is complete (as in Sec. 5.4: a human g that places
  the last cube ends the game at once) and is truncated after ``max_iterations``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv

from hrcopt.core import MetricSet, UtilityFunction
from hrcopt.errors import InvalidGameError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.tasks.assembly import ROBOT_ACTIONS, AssemblyTask, Board, Durations, get_case

LAST_HUMAN = {None: 0, "g": 1, "w": 2, "b": 3}


class AssemblyEnv(AECEnv):
    """The assembly puzzle of ``cubes`` cubes as an AEC game (see the module docstring)."""

    metadata = {"render_modes": ["ansi", "human"], "name": "hrcopt_assembly_v0", "is_parallelizable": False}

    def __init__(self, cubes: int = 3, durations: Durations | None = None, human_model: HumanModel | None = None,
                 reward: str | MetricSet = "time", max_iterations: int = 1000, render_mode: str | None = None) -> None:
        super().__init__()
        if isinstance(cubes, bool) or not isinstance(cubes, int) or cubes < 1:
            raise InvalidGameError(f"cubes must be an integer >= 1, got {cubes!r}")
        if human_model is not None and cubes < 2:
            raise InvalidGameError("with a simulated human the puzzle needs cubes >= 2 (the robot must get a turn)")
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
            raise InvalidGameError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidGameError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        if isinstance(reward, str):
            if reward != "time":
                metrics = get_case(reward)
                reward = metrics
        self.cubes = cubes
        self.durations = durations or Durations()
        self.human_model = human_model
        self.reward_kind = reward
        self.max_iterations = max_iterations
        self.render_mode = render_mode
        self.task = AssemblyTask(self.durations)
        self.possible_agents = ["robot"] if human_model is not None else ["human", "robot"]
        observation = spaces.MultiDiscrete([cubes + 1, 2, 4])
        self.observation_spaces = {a: observation for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(3) for a in self.possible_agents}
        self._utility = UtilityFunction()
        self._iteration = None
        if isinstance(reward, MetricSet):
            quantities = {}
            if reward.name == "C3":
                if human_model is None:
                    raise InvalidGameError("reward C3 needs the human model (Eq. 15); give human_model")
                from hrcopt.tasks.assembly import robot

                quantities = robot("C3", self.durations, human_model).quantities
            self._iteration = self.task.iteration(quantities)
        self.board = Board(cubes)
        self.last_human: str | None = None

    # -- spaces ------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    # -- the game ----------------------------------------------------------------------------
    def observe(self, agent: str) -> np.ndarray:
        return np.array([self.board.placed, int(self.board.wrong), LAST_HUMAN[self.last_human]], dtype=np.int64)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        if seed is not None or not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: {"time": 0.0} for a in self.agents}
        self.board = Board(self.cubes)
        self.last_human = None
        self.iterations = 0
        self.time = 0.0
        self.agent_selection = self.agents[0]
        if self.human_model is not None:
            self._simulated_human()

    def _share(self, seconds: float) -> None:
        for a in self.agents:
            self.rewards[a] += -seconds

    def _human_move(self, action: str) -> None:
        seconds = self.durations.human_time(action)
        self.time += seconds
        self.board = self.board.after_human(action)
        self.last_human = action
        if self.reward_kind == "time":
            self._share(seconds)
        elif "human" in self.rewards:
            self.rewards["human"] += self._utility.action_utilities(self._iteration, self.reward_kind, (action, "w"))[0]

    def _simulated_human(self) -> None:
        assert self.human_model is not None
        self._human_move(self.human_model.sample(self._rng))

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        if action is None or not self.action_spaces[agent].contains(np.int64(action) if np.ndim(action) == 0 else action):
            raise InvalidGameError(f"{agent}: action must be 0, 1 or 2 ({', '.join(self._names(agent))}), got {action!r}")
        name = self._names(agent)[int(action)]
        self._cumulative_rewards[agent] = 0.0
        for a in self.agents:
            self.rewards[a] = 0.0
        if agent == "human":
            self._human_move(name)
            finished = self.board.complete
            if not finished:
                self.agent_selection = "robot"
        else:
            seconds = self.durations.robot_time(name)
            self.time += seconds
            if self.reward_kind == "time":
                self._share(seconds)
            else:
                self.rewards["robot"] += self._utility.action_utilities(self._iteration, self.reward_kind, (self.last_human, name))[1]
            self.board = self.board.after_robot(name)
            self.iterations += 1
            finished = self.board.complete
            self.last_human = None
            if self.human_model is not None and not finished and self.iterations < self.max_iterations:
                self._simulated_human()
                finished = self.board.complete
            if not finished:
                self.agent_selection = self.agents[0]
        for a in self.agents:
            self.infos[a] = {"time": self.time, "iterations": self.iterations}
        if finished:
            self.terminations = {a: True for a in self.agents}
        elif self.iterations >= self.max_iterations:
            self.truncations = {a: True for a in self.agents}
        self._accumulate_rewards()
        if self.render_mode == "human":
            print(self.render())

    def _names(self, agent: str) -> tuple[str, ...]:
        return HUMAN_ACTIONS if agent == "human" else ROBOT_ACTIONS

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        return (f"cubes {self.board.placed}/{self.cubes}{' + a wrong cube' if self.board.wrong else ''}, "
                f"time {self.time:g} s, iteration {self.iterations}, next: {self.agent_selection}")

    def close(self) -> None:
        pass


def env(**kwargs: Any) -> AssemblyEnv:
    """PettingZoo's usual constructor name."""
    return AssemblyEnv(**kwargs)


__all__ = ["AssemblyEnv", "env"]
