"""Any finite task as a PettingZoo AEC environment, so that robot policies can be trained with
standard reinforcement-learning tools: the assembly puzzle, the team variant, a scenario file's
task.

The agents act in turn as in the task's iterations (``agent_selection`` follows the task's
order; the turn loop is the core one, :class:`hrcopt.core.task.Turn`). With models of the
humans (``humans``: agent name -> behaviour model), those humans are played inside the
environment with the environment's generator (``reset(seed=...)``) and only the other agents
act.

* Actions: ``Discrete(k)`` for an agent with k actions, in the agent's order (g, w, b for the
  puzzle's human; g, w, c for its robot). An action that is not legal now (``action_mask``) is
  refused.
* Observation of every agent: ``{"observation": Discrete(nodes), "action_mask": MultiBinary(k)}``:
  the node of the task in array form (:class:`~hrcopt.methods.tabular.TaskTable`: the state at
  the start of the iteration and the actions played so far in it: a Markov observation) and
  the agent's legal actions.
* Rewards: without ``reward`` (default): every agent receives minus the duration of every action
  played, so an episode's return is minus its time to completion (Table S1, Eq. 16). With a
  metric set (by name, C1, C2, C3 or a registered one, or a MetricSet) the acting agent receives
  its utility U of Eq. 12 for its action, given the actions before it and as if the agents after
  it passed (their action of no task progress, Table 2's w): a robot that learns to maximise it
  learns the paper's best response.
* The episode terminates when the task is complete (a human action that completes it ends the
  iteration at once) and is truncated after ``max_iterations``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv

from hrcopt.core.checker import check_metric_set
from hrcopt.core.task import Turn
from hrcopt.core.utility import MetricSet, UtilityFunction
from hrcopt.errors import InvalidGameError
from hrcopt.humans import inverse_draw
from hrcopt.methods.tabular import TaskTable, tabulate
from hrcopt.metrics import get_metric_set


class TaskEnv(AECEnv):
    """``task`` (any finite task) as an AEC game (see the module docstring)."""

    metadata = {"render_modes": ["ansi", "human"], "name": "hrcopt_task_v0", "is_parallelizable": False}

    def __init__(self, task: Any, humans: Mapping[str, Any] | None = None, reward: str | MetricSet | None = None,
                 max_iterations: int = 1000, render_mode: str | None = None) -> None:
        super().__init__()
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
            raise InvalidGameError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidGameError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.task = task
        self.humans = dict(humans or {})
        names = [a.name for a in task.agents]
        for h in self.humans:
            if h not in names or next(a for a in task.agents if a.name == h).kind != "human":
                raise InvalidGameError(f"{h!r} is not a human agent of the task; its agents are {', '.join(names)}")
        self.metrics: MetricSet | None = None
        self._robot = None
        if reward is not None:
            self.metrics = get_metric_set(reward, task)
            if self.metrics.quantities:
                if not self.humans:
                    names_q = ", ".join(q.name for q in self.metrics.quantities)
                    raise InvalidGameError(f"reward {self.metrics.name} reads {names_q} (Eq. 15), computed from the humans' "
                                           "behaviour: give the humans' models")
                from hrcopt.tasks.decisions import FrameworkRobot

                self._robot = FrameworkRobot(self.metrics, humans=self.humans)
            start = task.initial_state()
            check_metric_set(task, self.metrics, self._robot.iteration(start) if self._robot else start.iteration())
        self.max_iterations = max_iterations
        self.render_mode = render_mode
        self.table: TaskTable = tabulate(task)
        self.possible_agents = [n for n in names if n not in self.humans]
        if not self.possible_agents:
            raise InvalidGameError("every agent is simulated: the environment needs at least one acting agent")
        self._order = {a.name: k for k, a in enumerate(task.agents)}
        observation = spaces.Dict({"observation": spaces.Discrete(self.table.n_nodes),
                                   "action_mask": spaces.MultiBinary(max(len(a.actions) for a in task.agents))})
        self.observation_spaces = {a: observation for a in self.possible_agents}
        self.action_spaces = {a.name: spaces.Discrete(len(a.actions)) for a in task.agents if a.name in self.possible_agents}
        self._utility = UtilityFunction()

    # -- spaces ------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    # -- the game ----------------------------------------------------------------------------
    @property
    def node(self) -> int:
        return self.table.node(self.turn.start, self.turn.actions)

    def _mask(self, agent: str) -> np.ndarray:
        width = self.observation_spaces[self.possible_agents[0]]["action_mask"].n
        mask = np.zeros(width, dtype=np.int8)
        if not self.turn.over and self.turn.agent_name == agent:
            actions = self.task.agents[self._order[agent]].action_names
            for a in self.turn.legal_actions():
                mask[actions.index(a)] = 1
        return mask

    def observe(self, agent: str) -> dict[str, Any]:
        return {"observation": np.int64(self.node), "action_mask": self._mask(agent)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        if seed is not None or not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: {"time": 0.0, "iterations": 0} for a in self.agents}
        self.state = self.task.initial_state()
        self.turn = Turn.begin(self.state)
        self.iterations = 0
        self.time = 0.0
        self._advance()

    def _reward(self, agent: int, action: str, seconds: float) -> None:
        if self.metrics is None:
            for a in self.agents:
                self.rewards[a] += -seconds
            return
        name = self.task.agents[agent].name
        if name not in self.rewards:
            return
        iteration = self._robot.iteration(self.turn.start) if self._robot is not None else self.turn.iteration
        actions = list(self.turn.actions) + [action]
        for later in iteration.agents[len(actions):]:
            waits = [a.name for a in later.actions if a.duration == 0] or [later.action_names[0]]
            actions.append(waits[0])
        self.rewards[name] += self._utility.action_utilities(iteration, self.metrics, tuple(actions))[agent]

    def _play(self, action: str) -> None:
        k = self.turn.agent
        seconds = self.turn.iteration.duration(k, action)
        self._reward(k, action, seconds)
        self.time += seconds
        self.turn = self.turn.play(action)

    def _advance(self) -> None:
        """Play the simulated humans, end the iteration when it is over, and select the next
        acting agent (or end the episode)."""
        while True:
            if self.turn.over:
                self.state = self.turn.state
                self.iterations += 1
                if self.state.complete or self.iterations >= self.max_iterations:
                    return
                self.turn = Turn.begin(self.state)
            name = self.turn.agent_name
            if name in self.humans:
                agent = self.task.agents[self._order[name]]
                probabilities = self.humans[name].action_probabilities(self.turn.start, agent)
                legal = self.turn.legal_actions()
                total = sum(probabilities.get(a, 0.0) for a in legal)
                self._play(inverse_draw({a: probabilities.get(a, 0.0) / total for a in legal}, float(self._rng.random())))
                continue
            self.agent_selection = name
            return

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        space = self.action_spaces[agent]
        if action is None or not space.contains(np.int64(action) if np.ndim(action) == 0 else action):
            raise InvalidGameError(f"{agent}: action must be an integer in 0..{space.n - 1}, got {action!r}")
        name = self.task.agents[self._order[agent]].action_names[int(action)]
        if name not in self.turn.legal_actions():
            raise InvalidGameError(f"{agent}: action {int(action)} ({name!r}) is not legal now; "
                                   f"legal: {', '.join(self.turn.legal_actions())}")
        self._cumulative_rewards[agent] = 0.0
        for a in self.agents:
            self.rewards[a] = 0.0
        self._play(name)
        self._advance()
        for a in self.agents:
            self.infos[a] = {"time": self.time, "iterations": self.iterations}
        if self.state.complete and self.turn.over:
            self.terminations = {a: True for a in self.agents}
        elif self.iterations >= self.max_iterations and self.turn.over:
            self.truncations = {a: True for a in self.agents}
        self._accumulate_rewards()
        if self.render_mode == "human":
            print(self.render())

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        return f"{self.turn.start!r}, played {self.turn.actions}, time {self.time:g} s, iteration {self.iterations}"

    def close(self) -> None:
        pass


def env(task: Any, **kwargs: Any) -> TaskEnv:
    """PettingZoo's usual constructor name."""
    return TaskEnv(task, **kwargs)


__all__ = ["TaskEnv", "env"]
