"""The utility function f_u (Eq. 7) and its parts: constraints {G}, rewards {R}, metrics {M}
and weights {eps}.

The paper splits the utility of an action into a *constraint* part G (does the action make the
task progress? Table 2) and a *reward* part R computed from the performance metrics. Only the
reward part changes from one scenario to the next (C1 -> C2 -> C3): here that part is one
object, a :class:`MetricSet`, passed to :meth:`UtilityFunction.utility_profile`. The task's
:class:`Iteration` (agents, actions, constraints) and the utility's form (Eq. 12 for the
assembly task) stay the same.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol

from hrcopt.core.agents import Agent, check_duration
from hrcopt.core.profiles import ActionProfile, UtilityProfile
from hrcopt.errors import InvalidGameError, InvalidProbabilityError

Order = Literal["sequential", "simultaneous"]


class Constraint(Protocol):
    """{G}: the task constraint. ``task_progress(profile, i)`` is G_{A_{i,a}} of agent i's
    action in the profile: 1 progression, 0 none, -1 regression (Table 2)."""

    def task_progress(self, profile: ActionProfile, agent: int) -> float: ...


class RewardRule(Protocol):
    """{R}: the reward R_{A_{i,a}} of agent i's action in the profile, given the constraint
    values ``progress`` (G of every agent's action) and the iteration (its durations and
    named quantities)."""

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float: ...


def check_probabilities(probabilities: Mapping[str, float], what: str) -> dict[str, float]:
    """Validate a discrete distribution: each value in [0, 1], the sum 1 (to 1e-9)."""
    out: dict[str, float] = {}
    for name, p in probabilities.items():
        try:
            value = float(p)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"{what}: P({name}) must be a number in [0, 1], got {p!r}") from None
        if not (0.0 <= value <= 1.0) or math.isnan(value):
            raise InvalidProbabilityError(f"{what}: P({name}) must be in [0, 1], got {p!r}")
        out[name] = value
    total = sum(out.values())
    if abs(total - 1.0) > 1e-9:
        raise InvalidProbabilityError(f"{what}: probabilities must sum to 1, got {total:g} from {out}")
    return out


@dataclass(frozen=True)
class Iteration:
    """The situation at iteration k: the agents {N} with their feasible actions {A}^k (Eq. 3),
    the order in which they act, the task constraint {G}, the iteration time t used as the
    utility's scale (Eq. 12), named quantities that reward rules may read (e.g. t_C1, t_C2 of
    Eq. 15), and, for agents modelled as stochastic, their action probabilities (these become
    chance nodes in the game tree)."""

    agents: tuple[Agent, ...]
    constraint: Constraint
    iteration_time: float
    order: Order = "sequential"
    quantities: Mapping[str, float] = field(default_factory=dict)
    behaviour: Mapping[str, Mapping[str, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "agents", tuple(self.agents))
        if not self.agents:
            raise InvalidGameError("an iteration needs at least one agent")
        names = [a.name for a in self.agents]
        if len(set(names)) != len(names):
            raise InvalidGameError(f"agent names must be unique, got {names}")
        if self.order not in ("sequential", "simultaneous"):
            raise InvalidGameError(f"order must be 'sequential' or 'simultaneous', got {self.order!r}")
        t = check_duration(self.iteration_time, "iteration time t")
        if t <= 0:
            raise InvalidGameError(f"iteration time t must be > 0 s, got {self.iteration_time!r}")
        object.__setattr__(self, "iteration_time", t)
        checked = {}
        for agent_name, probs in self.behaviour.items():
            agent = self.agent(agent_name)
            for action in probs:
                agent.action(action)
            checked[agent_name] = check_probabilities(probs, f"behaviour of {agent_name!r}")
        object.__setattr__(self, "behaviour", checked)

    @property
    def agent_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.agents)

    def agent(self, name: str) -> Agent:
        for a in self.agents:
            if a.name == name:
                return a
        raise InvalidGameError(f"no agent {name!r}; agents are {', '.join(self.agent_names)}")

    def profile(self, actions: tuple[str, ...]) -> ActionProfile:
        """The action profile (Eq. 5) of the given action names, checked against {A_i}."""
        if len(actions) != len(self.agents):
            raise InvalidGameError(f"expected {len(self.agents)} actions, one per agent, got {actions}")
        for agent, action in zip(self.agents, actions):
            agent.action(action)
        return ActionProfile(self.agent_names, tuple(actions))

    def duration(self, agent: int, action: str) -> float:
        """t_{A_{i,a}} of agent i's action."""
        return self.agents[agent].action(action).duration

    def quantity(self, name: str) -> float:
        try:
            return float(self.quantities[name])
        except KeyError:
            raise InvalidGameError(
                f"the reward rule needs the quantity {name!r}; the iteration provides {sorted(self.quantities) or 'none'}"
            ) from None


@dataclass(frozen=True)
class WeightedReward:
    """One performance-metric term: the metrics {M} it stands for, its reward rule {R} and its
    weight eps in [0, 1] (Eq. 7)."""

    metrics: tuple[str, ...]
    rule: RewardRule
    weight: float = 1.0

    def __post_init__(self) -> None:
        if not (0.0 <= float(self.weight) <= 1.0):
            raise InvalidProbabilityError(f"weight eps of {self.metrics} must be in [0, 1], got {self.weight!r}")


@dataclass(frozen=True)
class MetricSet:
    """The performance-metric part of f_u: ({M}, {R}, {eps}). The combined reward of an action
    is ``R = sum_m eps_m R_m``; with no metric (the state of the art, C1 of Sec. 5.2) R = 1.

    Swapping C1 -> C2 -> C3, or a user's own metrics, is passing another MetricSet."""

    name: str
    terms: tuple[WeightedReward, ...] = ()
    description: str = ""

    @property
    def metrics(self) -> tuple[str, ...]:
        return tuple(m for term in self.terms for m in term.metrics)

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        """R_{A_{i,a}}: the weighted sum of the terms' rewards (1 when there is no metric)."""
        if not self.terms:
            return 1.0
        return sum(t.weight * t.rule.reward(profile, agent, progress, iteration) for t in self.terms)


def time_scaled_utility(duration: float, progress: float, reward: float, iteration_time: float) -> float:
    """Eq. 12: ``U_{A_{i,a}} = (1 / t_{A_{i,a}}) * G_{A_{i,a}} * R_{A_{i,a}} * t``.

    U is 0 where G = 0 (an action that does not make the task progress, such as a wait, whose
    duration may be 0). An action with G != 0 must last more than 0 s."""
    if progress == 0:
        return 0.0
    if duration <= 0:
        raise InvalidGameError(f"an action with task progress G={progress:g} must last > 0 s (Eq. 12 divides by it)")
    return progress * reward * iteration_time / duration


UtilityForm = Callable[[float, float, float, float], float]


@dataclass(frozen=True)
class UtilityFunction:
    """f_u of Eq. 7: from the iteration's constraints {G} and a metric set ({M}, {R}, {eps}),
    the utility profile (U)_A^k of every action profile. ``form(t_a, G, R, t)`` combines the
    parts for one action; the default is Eq. 12."""

    form: UtilityForm = time_scaled_utility

    def action_utilities(self, iteration: Iteration, metrics: MetricSet, actions: tuple[str, ...]) -> tuple[float, ...]:
        """(U_{A_1}, ..., U_{A_n}) of one action profile."""
        profile = iteration.profile(actions)
        progress = tuple(iteration.constraint.task_progress(profile, i) for i in range(len(actions)))
        return tuple(
            self.form(
                iteration.duration(i, actions[i]),
                progress[i],
                metrics.reward(profile, i, progress, iteration),
                iteration.iteration_time,
            )
            for i in range(len(actions))
        )

    def utility_profile(self, iteration: Iteration, metrics: MetricSet) -> UtilityProfile:
        """(U)_A^k = f_u({M}, {G}, {R}, {eps}) (Eq. 7) over every action profile of {A}^k."""
        action_sets = tuple(a.action_names for a in iteration.agents)
        table = {
            actions: self.action_utilities(iteration, metrics, actions) for actions in itertools.product(*action_sets)
        }
        return UtilityProfile(iteration.agent_names, action_sets, table)
