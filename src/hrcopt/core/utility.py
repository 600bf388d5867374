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
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol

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
    named quantities). A rule that reads named quantities lists them in ``quantities``
    (:class:`Quantity` objects that say how to compute each)."""

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float: ...


class Quantity(Protocol):
    """A named number a reward rule reads from the iteration (t_C1 of Eq. 15, say). The robot
    computes it when its metric set needs it: ``evaluate(context)`` gets the iteration (its
    humans' behaviour included) and the decision function d_{M,S} the robot uses."""

    name: str

    def evaluate(self, context: QuantityContext) -> float: ...


@dataclass(frozen=True)
class QuantityContext:
    """What a quantity is computed from: the iteration, with the action probabilities of its
    stochastic agents in ``behaviour`` (Sec. 5.4.1), the deciding agent's position in the
    order and the decision function (Any: a :class:`~hrcopt.core.decision.DecisionFunction`)."""

    iteration: Iteration
    agent: int
    decision: Any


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


@dataclass(frozen=True, eq=False)
class Iteration:
    """The situation at iteration k: the agents {N} with their feasible actions {A}^k (Eq. 3),
    the order in which they act, the task constraint {G}, the iteration time t used as the
    utility's scale (Eq. 12), named quantities that reward rules may read (e.g. t_C1, t_C2 of
    Eq. 15), for agents modelled as stochastic their action probabilities (these become
    chance nodes in the game tree), and the task state E^k it is played in (None for an
    iteration on its own, such as Figure 4's).

    Two iterations are equal when everything but the state is: the paper's iteration is the
    same every turn (Sec. 5.1.2), so a decision made in one state holds in every state whose
    iteration is equal (a method that plans ahead, such as Bellman's, also looks at the state)."""

    agents: tuple[Agent, ...]
    constraint: Constraint
    iteration_time: float
    order: Order = "sequential"
    quantities: Mapping[str, float] = field(default_factory=dict)
    behaviour: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    state: Any = None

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
        quantities = {}
        for name, value in dict(self.quantities).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidGameError(f"quantity {name!r} must be a number, got {value!r}")
            quantities[str(name)] = float(value)
        object.__setattr__(self, "quantities", quantities)
        checked = {}
        for agent_name, probs in self.behaviour.items():
            agent = self.agent(agent_name)
            for action in probs:
                agent.action(action)
            checked[agent_name] = check_probabilities(probs, f"behaviour of {agent_name!r}")
        object.__setattr__(self, "behaviour", checked)
        object.__setattr__(self, "_key", (
            self.agents, self.constraint, t, self.order, tuple(sorted(quantities.items())),
            tuple((a, tuple(p.items())) for a, p in checked.items()),
        ))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Iteration) and self._key == other._key  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(self._key)  # type: ignore[attr-defined]

    @property
    def agent_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.agents)

    def agent(self, name: str) -> Agent:
        for a in self.agents:
            if a.name == name:
                return a
        raise InvalidGameError(f"no agent {name!r}; agents are {', '.join(self.agent_names)}")

    def index(self, name: str) -> int:
        """Position of agent ``name`` in the iteration's order."""
        return self.agent_names.index(self.agent(name).name)

    def profile(self, actions: tuple[str, ...]) -> ActionProfile:
        """The action profile (Eq. 5) of the given action names, checked against {A_i}."""
        if len(actions) != len(self.agents):
            raise InvalidGameError(f"expected {len(self.agents)} actions, one per agent, got {actions}")
        for agent, action in zip(self.agents, actions):
            agent.action(action)
        return ActionProfile(self.agent_names, tuple(actions))

    def partial_profile(self, actions: tuple[str, ...]) -> ActionProfile:
        """The profile of the agents who acted so far (the first ``len(actions)`` of the
        order): an iteration in which the task is completed before every agent acts."""
        if len(actions) > len(self.agents):
            raise InvalidGameError(f"expected at most {len(self.agents)} actions, got {actions}")
        for agent, action in zip(self.agents, actions):
            agent.action(action)
        return ActionProfile(self.agent_names[: len(actions)], tuple(actions))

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

    def with_quantities(self, quantities: Mapping[str, float]) -> Iteration:
        """The same iteration with these named quantities added (or replaced)."""
        return replace(self, quantities={**self.quantities, **dict(quantities)})

    def with_behaviour(self, behaviour: Mapping[str, Mapping[str, float]]) -> Iteration:
        """The same iteration with these agents' action probabilities (chance nodes)."""
        return replace(self, behaviour={**self.behaviour, **dict(behaviour)})


@dataclass(frozen=True)
class WeightedReward:
    """One performance-metric term of Eq. 7: the metrics {M} it stands for, its weight eps in
    [0, 1] and its reward rule {R}. A term without a rule is measured and weighted only: it
    says what a planning robot minimises (``MetricSet.weights``) and leaves R unchanged."""

    metrics: tuple[str, ...]
    rule: RewardRule | None = None
    weight: float = 1.0

    def __post_init__(self) -> None:
        metrics = (self.metrics,) if isinstance(self.metrics, str) else tuple(self.metrics)
        if not metrics or not all(isinstance(m, str) and m for m in metrics):
            raise InvalidGameError(f"a metric term names at least one metric (non-empty strings), got {self.metrics!r}")
        object.__setattr__(self, "metrics", metrics)
        try:
            weight = float(self.weight)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"weight eps of {metrics} must be a number in [0, 1], got {self.weight!r}") from None
        if isinstance(self.weight, bool) or not (0.0 <= weight <= 1.0):
            raise InvalidProbabilityError(f"weight eps of {metrics} must be in [0, 1], got {self.weight!r}")
        object.__setattr__(self, "weight", weight)


@dataclass(frozen=True, eq=False)
class MetricSet:
    """The performance-metric part of f_u: ({M}, {R}, {eps}). The combined reward of an action
    is ``R = sum_m eps_m R_m`` over the terms that have a rule; with none (the state of the
    art, C1 of Sec. 5.2) R = 1.

    Swapping C1 -> C2 -> C3, or a user's own metrics, is passing another MetricSet; changing
    what matters and how much is :meth:`with_weights`. A metric set declares the quantities
    its rules read (:attr:`quantities`: t_C1 and t_C2 of Eq. 15 for C3); the robot computes
    them when, and only when, a metric set needs them. Metric sets compare by identity."""

    name: str
    terms: tuple[WeightedReward, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidGameError(f"a metric set needs a non-empty name, got {self.name!r}")
        terms = tuple(self.terms)
        for t in terms:
            if not isinstance(t, WeightedReward):
                raise InvalidGameError(f"metric set {self.name!r}: terms must be WeightedReward, got {type(t).__name__}")
        object.__setattr__(self, "terms", terms)

    @property
    def metrics(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(m for term in self.terms for m in term.metrics))

    @property
    def weights(self) -> dict[str, float]:
        """eps of each metric {M} (Eq. 7): what a robot that plans over the whole task
        minimises, ``sum_m eps_m E[metric m]``."""
        out: dict[str, float] = {}
        for term in self.terms:
            for m in term.metrics:
                out[m] = out.get(m, 0.0) + term.weight
        return out

    @property
    def quantities(self) -> tuple[Quantity, ...]:
        """The named quantities the rules read, each once (by name)."""
        found: dict[str, Quantity] = {}
        for term in self.terms:
            for q in getattr(term.rule, "quantities", ()) or ():
                found.setdefault(q.name, q)
        return tuple(found.values())

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        """R_{A_{i,a}}: the weighted sum of the terms' rewards (1 when no term has a rule)."""
        rules = [t for t in self.terms if t.rule is not None]
        if not rules:
            return 1.0
        return sum(t.weight * t.rule.reward(profile, agent, progress, iteration) for t in rules)  # type: ignore[union-attr]

    def with_weights(self, weights: Mapping[str, float] | None = None, /, **more: float) -> MetricSet:
        """The paper's central operation (Eq. 7): the same metric set with other weights eps.
        A metric one of the terms stands for gets that term's weight; a metric no term has is
        added as a measured-only term (it changes what a planning robot minimises, not R).
        The new set is named after the old one and its weights, e.g. ``C2[time_to_completion=0.5]``."""
        wanted = {**dict(weights or {}), **more}
        if not wanted:
            raise InvalidGameError(f"with_weights needs at least one metric=eps for metric set {self.name!r}")
        terms = list(self.terms)
        for metric, eps in wanted.items():
            owners = [k for k, t in enumerate(terms) if metric in t.metrics]
            if not owners:
                terms.append(WeightedReward((metric,), None, eps))
                continue
            for k in owners:
                others = [m for m in terms[k].metrics if m != metric and m in wanted and wanted[m] != eps]
                if others:
                    raise InvalidGameError(
                        f"metric set {self.name!r}: {metric!r} and {others[0]!r} share one term (one weight); "
                        f"got different weights {eps!r} and {wanted[others[0]]!r}"
                    )
                terms[k] = replace(terms[k], weight=eps)
        label = ",".join(f"{m}={float(e):g}" for m, e in wanted.items())
        return MetricSet(f"{self.name}[{label}]", tuple(terms), self.description)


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
