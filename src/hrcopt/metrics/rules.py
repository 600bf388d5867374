"""Reward rules {R} (Eq. 7) and the quantities they read.

Rules, addressed by name so that a scenario file can pick them without code
(:data:`REWARD_RULES`, ``reward_rule(name, **parameters)``):

* ``constant``: R = value (C1 of Sec. 5.2 is R = 1);
* ``faster-agent-yields``: Eq. 13, the slower agent does not interfere with a faster agent's
  good action (C2);
* ``expected-time``: Eq. 14, Eq. 13 only when t_C2 < t_C1 (Eq. 15), else R = 1 (C3); registered by
  :mod:`hrcopt.metrics.sets`, since its quantities default to Eq. 15 under that module's C1 and C2;
* ``posture-comfort``: the human-posture metric of the gutter example (Sec. 3).

Quantities (:class:`~hrcopt.core.utility.Quantity`): :class:`TimePerUnit` is Eq. 15 for any
task, the expected time per task unit when the robot decides by a given metric set;
:class:`FixedQuantity` a number. A rule lists the quantities it reads in ``quantities``; the
robot computes them when its metric set needs them (:attr:`MetricSet.quantities`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from hrcopt.core import generated
from hrcopt.core.memo import BoundedCache, Immutable
from hrcopt.core.profiles import ActionProfile
from hrcopt.core.registry import Registry
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet, ProfileTable, Quantity, QuantityContext
from hrcopt.errors import HrcoptError, InvalidGameError
from hrcopt.metrics.catalogue import ISO_GUTTER_COMFORT, ComfortRange, posture_discomfort

#: Eq. 15 as the authors' code computes it: rounded to 4 decimals before t_C2 < t_C1.
ROUND_TIME_PER_UNIT = 4


# ---------------------------------------------------------------------------------------------
# Quantities


@dataclass(frozen=True)
class FixedQuantity:
    """A named number, the same in every iteration (it reads no human's behaviour)."""

    name: str
    value: float
    reads_behaviour = False

    def evaluate(self, context: QuantityContext) -> float:
        return float(self.value)


@dataclass(frozen=True, eq=False)
class TimePerUnit(Immutable):
    """Eq. 15 for any task: the expected time per task unit when the deciding agent reacts by
    the decision function under ``metrics``,

        t_C = sum_p P(p) T(p, r(p)) / sum_p P(p) N_c(p, r(p)),

    over the combinations p of the actions of the agents it observes (those before it in a
    sequential iteration), weighted by their action probabilities (Sec. 5.4.1); r(p) is the
    decision after p, T the profile's time (sum of the durations, or the longest for
    simultaneous moves) and N_c the task units the profile completes (the actions'
    ``units``: the cubes placed). Rounded to 4 decimals as in the authors' code; infinite
    when no unit is ever completed. When ``metrics`` reads quantities itself (Eq. 15 of a set
    that is C3-like), they are computed first, in the same iteration."""

    name: str
    metrics: MetricSet

    def evaluate(self, context: QuantityContext) -> float:
        it = context.iteration
        k = context.agent
        observed = it.agents[:k] if it.order == "sequential" else ()
        if not observed:
            raise InvalidGameError(
                f"quantity {self.name!r} (Eq. 15) averages over the actions the robot observes; "
                f"agent {it.agents[k].name!r} observes none"
            )
        behaviour = it.behaviour
        names = [a.name for a in observed]
        for name in names:
            if name not in behaviour:
                raise InvalidGameError(
                    f"quantity {self.name!r} (Eq. 15) weighs the actions of {name!r} by their probabilities: "
                    "give its behaviour (a human model)"
                )
        # The decisions after each observed combination do not depend on the quantities (but
        # those of a metric set that reads its own, computed first), nor, for a method that
        # looks at the iteration only, on the observed agents' probabilities (the subgame after
        # their actions has no node of theirs): without them, every human model shares them.
        decision = context.decision
        plans_ahead = bool(getattr(decision, "plans_ahead", False))
        bare = it.without_quantities()
        inner = self.metrics.quantities  # a metric set that reads quantities of its own (built before this one)
        if inner:
            inside = QuantityContext(bare, context.agent, decision)
            bare = bare.with_quantities({q.name: q.evaluate(inside) for q in inner})
        if not plans_ahead:
            bare = bare.without_behaviour(names)
        key = (bare, self.metrics, decision, bare.state if plans_ahead else None)
        entry = _REACTION_OUTCOMES.get(key)
        if entry is None:
            combos = tuple(itertools.product(*(a.action_names for a in observed)))
            entry = _REACTION_OUTCOMES.put(key, (combos, [None] * len(combos)))  # (T, N_c) once needed
        combos, outcomes = entry
        if len(names) == 1:  # P(p) of each combination (the product in the combination's order)
            probs = behaviour[names[0]]
            weights = [probs.get(x, 0.0) for (x,) in combos]
        else:
            probabilities = [behaviour[name] for name in names]
            weights = [math.prod([probs.get(x, 0.0) for probs, x in zip(probabilities, combo)]) for combo in combos]
        time = units = 0.0
        for i, p in enumerate(weights):
            if p > 0:
                found = outcomes[i]
                if found is None:
                    found = outcomes[i] = self._outcome(bare, decision, dict(zip(names, combos[i])))
                time += p * found[0]
                units += p * found[1]
        if units <= 0:
            return math.inf
        return round(time / units, ROUND_TIME_PER_UNIT)

    def _outcome(self, bare: Iteration, decision: Any, given: dict[str, str]) -> tuple[float, float]:
        """(T, N_c) of the profile the decision function makes of ``given``."""
        solution = decision.decide(bare, self.metrics, given)
        if solution.profile is None:
            raise InvalidGameError(
                f"quantity {self.name!r} (Eq. 15): the decision of {self.metrics.name!r} after {given} is a lottery, "
                "not a single action profile"
            )
        moves = [bare.agents[i].action(x) for i, x in enumerate(solution.profile.actions)]
        durations = [m.duration for m in moves]
        return (max(durations) if bare.order == "simultaneous" else sum(durations)), sum(m.units for m in moves)


#: (T, N_c) of the decision after each observed combination, per (iteration without quantities
#: and observed behaviour, metric set, decision function): shared by every human model.
_REACTION_OUTCOMES = BoundedCache(4096)


# ---------------------------------------------------------------------------------------------
# Reward rules


@dataclass(frozen=True)
class ConstantReward:
    """R = ``value`` for every action (C1 of Sec. 5.2 is R = 1)."""

    value: float = 1.0
    quantities: ClassVar[tuple] = ()  # reads none

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return float(self.value)

    def rewards(self, table: ProfileTable, durations: np.ndarray, iteration: Iteration) -> np.ndarray:
        return np.full(table.G.shape, float(self.value))

    def duration_rewards(self, table: ProfileTable, profiles: range) -> Callable[[list[float]], list[float]] | None:
        """R = value in every (profile, agent) of ``profiles``, whatever the durations
        (:class:`~hrcopt.core.utility.RewardRule`); None for a value that is not a plain number
        (equal values could then give other floats) or a subclass with a reward of its own."""
        if type(self).reward is not ConstantReward.reward or type(self.value) not in (int, float):
            return None
        values = [float(self.value)] * (len(profiles) * len(table.action_sets))
        return lambda flat: values


@dataclass(frozen=True)
class FasterAgentYields:
    """Eq. 13 (C2, time to completion): R_{i,a} = -1 if G_{i,a} > 0 and another agent i' did
    a' with G_{i',a'} = 1 and t_{i',a'} < t_{i,a}; else 1. The slower agent is penalised for
    acting when the faster one did the good action."""

    quantities: ClassVar[tuple] = ()  # reads none

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        if progress[agent] <= 0:
            return 1.0
        mine = None  # t_{i,a}, read when another agent did a good action
        for other, g in enumerate(progress):
            if g == 1 and other != agent:
                agents, actions = iteration.agents, profile.actions
                if mine is None:
                    mine = agents[agent].duration_of(actions[agent])
                if agents[other].duration_of(actions[other]) < mine:
                    return -1.0
        return 1.0

    def duration_rewards(self, table: ProfileTable, profiles: range) -> Callable[[list[float]], list[float]] | None:
        """Eq. 13 in every (profile, agent) of ``profiles`` from the durations ``flat`` alone
        (:class:`~hrcopt.core.utility.RewardRule`): per cell with G > 0, the slot of its own
        action's duration and those of the other agents' actions with G = 1, compared as
        :meth:`reward` compares them; R = 1 elsewhere. None for a subclass with a reward of its
        own. The function is written out for the cells (:func:`hrcopt.core.generated.function`):
        one comparison per other agent's good action, no loop."""
        if type(self).reward is not FasterAgentYields.reward:
            return None
        cells = []
        for p in profiles:
            progress, slots = table.progress[p], table.index[p]
            for i, g in enumerate(progress):
                others = [slots[o] for o, h in enumerate(progress) if h == 1 and o != i] if g > 0 else []
                faster = " or ".join(f"flat[{o}] < flat[{slots[i]}]" for o in others)
                cells.append(f"(-1.0 if {faster} else 1.0)" if faster else "1.0")
        return generated.function("rewards", ["def rewards(flat):", f"    return [{', '.join(cells)}]"], {})

    def rewards(self, table: ProfileTable, durations: np.ndarray, iteration: Iteration) -> np.ndarray:
        """Eq. 13 in every profile at once: another agent did a good action faster than i's
        when the quickest good action of the profile is quicker than i's (i's own is not: t < t
        is false)."""
        G = table.G
        quickest = np.where(G == 1, durations, np.inf).min(axis=1, keepdims=True)
        return np.where((G > 0) & (quickest < durations), -1.0, 1.0)


@dataclass(frozen=True)
class ExpectedTimeRule:
    """Eq. 14 (C3, time to completion considering human errors): Eq. 13's penalty applies only
    when t_C2 < t_C1 (Eq. 15: C2 is expected to be faster for this human); otherwise R = 1, as
    in C1. A tie goes to C1. ``baseline`` and ``faster`` are the quantities t_C1 and t_C2.

    Eq. 14 as printed drops Eq. 13's ``t_{i',a'} < t_{i,a}``; keeping it makes C3's utilities
    exactly C2's when C2 is selected ("we select between C1 and C2", Sec. 5.4) and changes no
    robot choice."""

    baseline: Quantity
    faster: Quantity

    @property
    def quantities(self) -> tuple[Quantity, ...]:
        return (self.baseline, self.faster)

    def for_iteration(self, iteration: Iteration) -> FasterAgentYields | ConstantReward:
        """The rule Eq. 14 amounts to in ``iteration``: Eq. 13 when t_C2 < t_C1, else R = 1
        (C1). A C3 robot is a C2 or a C1 robot, chosen by Eq. 15 for its human."""
        if iteration.quantity(self.faster.name) < iteration.quantity(self.baseline.name):
            return _EQ_13
        return _R_ONE

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return self.for_iteration(iteration).reward(profile, agent, progress, iteration)

    def rewards(self, table: ProfileTable, durations: np.ndarray, iteration: Iteration) -> np.ndarray:
        return self.for_iteration(iteration).rewards(table, durations, iteration)


_EQ_13 = FasterAgentYields()
_R_ONE = ConstantReward(1.0)


@dataclass(frozen=True)
class PostureComfortReward:
    """The reward of the posture metric (Sec. 3): ``R = 1 - 2 d`` for every agent, d the
    discomfort (:func:`~hrcopt.metrics.catalogue.posture_discomfort`) of the posture the
    profile imposes on the human agents (the worst one when there are several). A comfortable
    posture is worth 1, a not-recommended one -1; the term is shared by the team, as the
    gutter is.

    The angle of an action is ``angles[name]`` when ``angles`` is given, else the action's
    name read as a number of degrees."""

    angles: Mapping[str, float] = field(default_factory=dict)
    comfort: ComfortRange = ISO_GUTTER_COMFORT
    quantities: ClassVar[tuple] = ()  # reads none

    def angle(self, action: str) -> float:
        if action in self.angles:
            return float(self.angles[action])
        try:
            return float(action)
        except ValueError:
            raise InvalidGameError(
                f"the posture rule needs the angle of action {action!r}: give it in 'angles' or name the action by its angle"
            ) from None

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        humans = [i for i, a in enumerate(iteration.agents) if a.kind == "human"]
        if not humans:
            return 1.0
        worst = max(posture_discomfort(self.angle(profile.actions[i]), self.comfort) for i in humans)
        return 1.0 - 2.0 * worst


RuleFactory = Callable[..., Any]


@dataclass(frozen=True)
class RuleSpec:
    """A named reward rule: its factory, its parameters (name -> description), the equation it
    implements and the names of the quantities it reads (the factory gets them, as Quantity
    objects, in ``quantities``)."""

    name: str
    factory: RuleFactory
    parameters: Mapping[str, str]
    description: str
    quantities: tuple[str, ...] = ()


def _posture_comfort(angles: Mapping[str, float] | None = None, comfort: Iterable[float] | None = None) -> PostureComfortReward:
    bounds = ComfortRange(*comfort) if comfort is not None else ISO_GUTTER_COMFORT
    return PostureComfortReward(dict(angles or {}), bounds)


REWARD_RULES: Registry[RuleSpec] = Registry("reward rule", RuleSpec, {
    "constant": RuleSpec("constant", ConstantReward, {"value": "the reward of every action (default 1)"},
                         "R = value (C1 of Sec. 5.2: R = 1)"),
    "faster-agent-yields": RuleSpec("faster-agent-yields", FasterAgentYields, {},
                                    "Eq. 13: R = -1 for the slower agent acting when a faster one did a good action"),
    "posture-comfort": RuleSpec("posture-comfort", _posture_comfort,
                                {"angles": "action name -> angle in degrees (default: the name is the angle)",
                                 "comfort": "[low, high, limit_low, limit_high] in degrees (default [-20, 20, -30, 30])"},
                                "Sec. 3 posture: R = 1 - 2 d, d the human's ISO 11226-style discomfort"),
})


def reward_rule(name: str, quantities: Mapping[str, Quantity] | None = None, **parameters: Any) -> Any:
    """Build the reward rule called ``name`` with its parameters; ``quantities`` (name ->
    Quantity) replaces the default definitions of the quantities the rule reads."""
    spec = REWARD_RULES[name]
    unknown = set(parameters) - set(spec.parameters)
    if unknown:
        allowed = ", ".join(spec.parameters) or "none"
        raise InvalidGameError(f"reward rule {name!r} has no parameter {', '.join(sorted(unknown))}; allowed: {allowed}")
    try:
        if spec.quantities:
            return spec.factory(quantities=quantities, **parameters)
        return spec.factory(**parameters)
    except HrcoptError:
        raise
    except (TypeError, ValueError) as exc:
        raise InvalidGameError(f"reward rule {name!r}: bad parameters {parameters}: {exc}") from None


def register_reward_rule(spec: RuleSpec, replace: bool = False) -> None:
    """Make a reward rule available by name (in scenario files too); a name already taken needs ``replace=True``."""
    REWARD_RULES.register(spec, replace=replace)
