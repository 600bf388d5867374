"""The utility function f_u (Eq. 7) and its parts: rewards {R}, metrics {M} and weights {eps}
over the constraints {G} of the iteration (:mod:`hrcopt.core.iteration`).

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
from dataclasses import dataclass, replace
from typing import Any, NamedTuple, Protocol

import numpy as np

from hrcopt.core import generated
from hrcopt.core.iteration import Iteration
from hrcopt.core.memo import BoundedCache, Immutable, snapshot, value_key
from hrcopt.core.profiles import ActionProfile, UtilityProfile
from hrcopt.errors import InvalidGameError, InvalidProbabilityError


class RewardRule(Protocol):
    """{R}: the reward R_{A_{i,a}} of agent i's action in the profile, given the constraint
    values ``progress`` (G of every agent's action) and the iteration (its durations and
    named quantities; not its humans' behaviour nor its state: f_u of Eq. 7 has no
    probabilities, and utilities are cached per iteration without them).

    Optional parts, which the utility function uses when a rule has them:

    * ``quantities``: the :class:`Quantity` objects (or names) of the quantities the rule
      reads; a rule with ``quantities = ()`` reads none. A rule without the attribute may read
      any quantity of the iteration.
    * ``for_iteration(iteration) -> RewardRule``: the rule this one amounts to in that
      iteration (Eq. 14 is Eq. 13 when t_C2 < t_C1, else R = 1); it must give the same
      rewards there.
    * ``rewards(table, durations, iteration) -> array``: R of every agent in every profile at
      once, shape (profiles, agents), from the :class:`ProfileTable` (its ``G``, ``slots`` and
      profiles) and the durations of each profile's actions (same shape): the same numbers as
      ``reward``, with no Python work per profile. A rule without it is asked profile by
      profile.
    * ``duration_rewards(table, profiles) -> callable | None``: for a rule whose R reads the
      profile, G and the durations of the actions only (not t, the quantities, the behaviour
      or the state), a function of the durations ``flat`` (every agent's actions, one agent
      after the other) giving R of every (profile, agent) of the ``profiles`` (positions in the
      :class:`ProfileTable` ``table``), profile after profile: the numbers ``reward`` gives in
      every iteration with those durations (None where the rule cannot promise it). The
      compiled Eq. 7 of :meth:`UtilityFunction.compiled_rows` is made of them."""

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float: ...


class Quantity(Protocol):
    """A named number a reward rule reads from the iteration (t_C1 of Eq. 15, say). The robot
    computes it when its metric set needs it: ``evaluate(context)`` gets the iteration (its
    humans' behaviour included) and the decision function d_{M,S} the robot uses."""

    name: str

    def evaluate(self, context: QuantityContext) -> float: ...


class QuantityContext(NamedTuple):
    """What a quantity is computed from: the iteration, with the action probabilities of its
    stochastic agents in ``behaviour`` (Sec. 5.4.1), the deciding agent's position in the
    order and the decision function (Any: a :class:`~hrcopt.core.decision.DecisionFunction`).
    A named tuple: a robot for each new human model makes one."""

    iteration: Iteration
    agent: int
    decision: Any


@dataclass(frozen=True)
class WeightedReward:
    """One performance-metric term of Eq. 7: the metrics {M} it stands for, its weight eps in
    [0, 1] and its reward rule {R}. A term without a rule is measured and weighted only: it
    says what a planning robot minimises (``MetricSet.weights``) and leaves R unchanged.

    A rule that is not a value (hashable with a hash of its own) is kept as a deep copy made
    here: changing the rule object afterwards does not change this term, and a term built from
    the changed object gets its own utilities."""

    metrics: tuple[str, ...]
    rule: RewardRule | None = None
    weight: float = 1.0

    def __post_init__(self) -> None:
        if self.rule is not None:  # a rule that is not a value: the term's own copy (see Iteration)
            object.__setattr__(self, "rule", snapshot(self.rule))
        metrics = (self.metrics,) if isinstance(self.metrics, str) else tuple(self.metrics)
        if not metrics or not all(isinstance(m, str) and m for m in metrics):
            raise InvalidGameError(f"a metric term names at least one metric (non-empty strings), got {self.metrics!r}")
        object.__setattr__(self, "metrics", metrics)
        object.__setattr__(self, "weight", weight_eps(self.weight, str(metrics)))


def weight_eps(value: object, what: str) -> float:
    """A weighting coefficient eps of Eq. 7 ("between 0 and 1", Sec. 4.2) as a float, for the
    metric(s) ``what``; otherwise InvalidProbabilityError naming them and the value. The one
    rule of every weight: a metric set's terms, ``--weights`` and a planning robot's objective
    (whose argmin does not change when every weight is multiplied by the same number, so
    time=1,errors=200 is time=0.005,errors=1)."""
    try:
        weight = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidProbabilityError(f"weight eps of {what} must be a number in [0, 1] (Eq. 7), got {value!r}") from None
    if isinstance(value, bool) or not (0.0 <= weight <= 1.0):
        raise InvalidProbabilityError(f"weight eps of {what} must be in [0, 1] (Eq. 7), got {value!r}")
    return weight


@dataclass(frozen=True, eq=False)
class MetricSet(Immutable):
    """The performance-metric part of f_u: ({M}, {R}, {eps}). The combined reward of an action
    is ``R = sum_m eps_m R_m`` over the terms that have a rule; with none (the state of the
    art, C1 of Sec. 5.2) R = 1.

    Swapping C1 -> C2 -> C3, or a user's own metrics, is passing another MetricSet; changing
    what matters and how much is :meth:`with_weights`. A metric set declares the quantities
    its rules read (:attr:`quantities`: t_C1 and t_C2 of Eq. 15 for C3); the robot computes
    them when, and only when, a metric set needs them. Metric sets compare by identity; they are
    immutable by construction (each term holds its own rule, see :class:`WeightedReward`), so
    a copy of one is itself and the caches key by the object."""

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
        cached = self.__dict__.get("_quantities")
        if cached is None:
            found: dict[str, Quantity] = {}
            for term in self.terms:
                for q in getattr(term.rule, "quantities", ()) or ():
                    found.setdefault(q.name, q)
            cached = tuple(found.values())
            object.__setattr__(self, "_quantities", cached)
        return cached

    @property
    def rules(self) -> tuple[tuple[float, RewardRule], ...]:
        """(eps, R) of every term that has a reward rule, in order."""
        found = self.__dict__.get("_rules")
        if found is None:
            found = tuple((t.weight, t.rule) for t in self.terms if t.rule is not None)
            object.__setattr__(self, "_rules", found)
        return found

    def rules_in(self, iteration: Iteration) -> tuple[tuple[float, RewardRule], ...]:
        """(eps, R) of every term with a rule, each rule as it stands in ``iteration`` (its
        ``for_iteration``, when it has one: Eq. 14 in an iteration is Eq. 13 or R = 1)."""
        rules = self.rules
        specialised = self.__dict__.get("_specialised")
        if specialised is None:  # whether a rule has a for_iteration (else the rules are themselves in every iteration)
            specialised = any(getattr(rule, "for_iteration", None) is not None for _, rule in rules)
            object.__setattr__(self, "_specialised", specialised)
        if not specialised:
            return rules
        out = []
        for weight, rule in rules:
            specialise = getattr(rule, "for_iteration", None)
            out.append((weight, specialise(iteration) if specialise is not None else rule))
        return tuple(out)

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        """R_{A_{i,a}}: the weighted sum of the terms' rewards (1 when no term has a rule)."""
        rules = self.rules
        if not rules:
            return 1.0
        return sum(w * rule.reward(profile, agent, progress, iteration) for w, rule in rules)  # type: ignore[union-attr]

    @property
    def read_metrics(self) -> tuple[str, ...]:
        """The metrics of the terms that have a reward rule: those whose weight changes R (Eq. 7)."""
        return tuple(dict.fromkeys(m for term in self.terms if term.rule is not None for m in term.metrics))

    def with_weights(self, weights: Mapping[str, float] | None = None, /, *, measured_only: bool = True,
                     **more: float) -> MetricSet:
        """The paper's central operation (Eq. 7): the same metric set with other weights eps.
        A metric one of the terms stands for gets that term's weight; a metric no term has is
        added as a measured-only term (it changes what a planning robot minimises, not R), or,
        with ``measured_only=False``, refused when no term with a rule reads it (a weight that
        would change no decision: what ``--weights`` asks). The new set is named after the old
        one and its weights, e.g. ``C2[time_to_completion=0.5]``."""
        wanted = {**dict(weights or {}), **more}
        if not wanted:
            raise InvalidGameError(f"with_weights needs at least one metric=eps for metric set {self.name!r}")
        if not measured_only:
            unread = [m for m in wanted if m not in self.read_metrics]
            if unread:
                reads = ", ".join(self.read_metrics) or "none (R = 1)"
                raise InvalidGameError(f"metric set {self.name!r} has no term whose rule reads {unread[0]!r} (the metrics "
                                       f"its terms read: {reads}): a weight on it would change no decision")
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

#: Utility tables f_u(iteration, metric set) computed so far (Sec. 5.1.2: the same every turn).
UTILITY_TABLES = BoundedCache(8192)
_PROFILES = BoundedCache(1024)


@dataclass(frozen=True, eq=False)
class ProfileTable:
    """Every action profile of an iteration's shape (its agents' names and actions, its
    constraint: :attr:`Iteration.shape`), in the order of ``itertools.product`` over the
    agents' actions (the leaves of the tree, left to right): the action names, the
    :class:`ActionProfile`, the constraint values G of each agent (Table 2: they depend on the
    profile only, not on the durations), also as an array ``G`` of shape (profiles, agents),
    and ``index``, the position of each agent's action among all the agents' actions listed
    one agent after the other (what an iteration's durations are read by), also as an array
    ``slots`` (:meth:`durations_in`);
    ``on_scale`` whether every G is -1, 0 or 1; ``moving`` where G != 0 and ``moving_slots``
    the actions that have G != 0 in some profile (those Eq. 12 divides by the duration of).
    Iterations that differ in their durations only share one table."""

    action_sets: tuple[tuple[str, ...], ...]
    actions: tuple[tuple[str, ...], ...]
    profiles: tuple[ActionProfile, ...]
    progress: tuple[tuple[float, ...], ...]
    index: tuple[tuple[int, ...], ...]
    on_scale: bool
    moving_slots: frozenset[int]

    @classmethod
    def of(cls, iteration: Iteration) -> ProfileTable:
        shape = iteration.shape
        found = _PROFILES.get(shape)
        if found is not None:
            return found
        names = iteration.agent_names
        action_sets = tuple([a.action_names for a in iteration.agents])
        actions = tuple(itertools.product(*action_sets))
        profiles = tuple([ActionProfile.of(names, combo) for combo in actions])
        task_progress, n = iteration.constraint.task_progress, range(len(names))
        flat = [float(task_progress(p, i)) for p in profiles for i in n]
        progress = tuple(zip(*[iter(flat)] * len(n)))  # one row of the agents' G per profile
        offsets = itertools.accumulate([len(a) for a in action_sets[:-1]], initial=0)
        index = tuple(itertools.product(*[range(o, o + len(a)) for o, a in zip(offsets, action_sets)]))
        on_scale = set(flat) <= {-1.0, 0.0, 1.0}  # Table 2's scale (NaN is not on it)
        moving_slots = frozenset(itertools.compress(itertools.chain.from_iterable(index), flat))  # G != 0 (a NaN too)
        table = object.__new__(cls)  # the fields as computed, without the frozen dataclass's __init__
        table.__dict__.update(action_sets=action_sets, actions=actions, profiles=profiles, progress=progress, index=index,
                              on_scale=on_scale, moving_slots=moving_slots)
        return _PROFILES.put(shape, table)

    def _array(self, name: str, make: Callable[[], np.ndarray]) -> np.ndarray:
        """A read-only array of the table, made when first asked (a table small enough for f_u
        in plain Python needs none)."""
        found = self.__dict__.get(name)
        if found is None:
            found = make()
            found.flags.writeable = False
            object.__setattr__(self, name, found)
        return found

    @property
    def G(self) -> np.ndarray:
        """The constraint values G as an array of shape (profiles, agents)."""
        return self._array("_G", lambda: np.array(self.progress, dtype=float).reshape(len(self.actions), len(self.action_sets)))

    @property
    def slots(self) -> np.ndarray:
        """``index`` as an array of shape (profiles, agents)."""
        return self._array("_slots", lambda: np.array(self.index, dtype=np.intp).reshape(len(self.actions), len(self.action_sets)))

    @property
    def moving(self) -> np.ndarray:
        """Where G != 0, shape (profiles, agents)."""
        return self._array("_moving", lambda: self.G != 0)

    def durations_in(self, iteration: Iteration) -> np.ndarray:
        """t_{A_{i,a}} of each agent's action in each profile, shape (profiles, agents)."""
        return np.array([t for durations in iteration.durations for t in durations])[self.slots]


def _read_quantities(iteration: Iteration, rules: tuple[tuple[float, Any], ...]) -> tuple:
    """The part of the iteration's quantities the rules read: the ones they declare, or all
    when a rule does not declare what it reads."""
    if not iteration.quantities or not rules:
        return ()
    names: set[str] = set()
    for _, rule in rules:
        declared = getattr(rule, "quantities", None)
        if declared is None:
            return tuple(sorted(iteration.quantities.items()))
        for q in declared:
            names.add(q if isinstance(q, str) else q.name)
    if not names:  # the rules as they stand read none (a C3 rule once Eq. 14 has chosen)
        return ()
    return tuple((n, iteration.quantities[n]) for n in sorted(names) if n in iteration.quantities)


class UtilityTable(tuple):
    """The utilities of every action profile (Eq. 7), one tuple of the agents' utilities per
    profile in the order of :class:`ProfileTable`: a tuple of tuples, equal and hashed by its
    values (the game tree's leaves, :func:`hrcopt.methods.extensive.iteration_arrays`)."""


#: f_u over a profile table of at most this many profiles is computed in plain Python, profile by
#: profile (each rule's ``reward``); above, a rule at a time over arrays when every rule gives
#: its ``rewards`` (else profile by profile still): on the assembly task's 9 profiles numpy's call
#: overhead exceeds the whole loop.
PLAIN_PYTHON_PROFILES = 64


def _moving_without_time(table: ProfileTable, flat: list[float]) -> None:
    """Eq. 12 divides by the duration of every action with G != 0: raise InvalidGameError when
    one of them lasts 0 s (naming the G of the first such profile's action)."""
    if not table.moving_slots.isdisjoint([k for k, d in enumerate(flat) if not d > 0]):
        g = next(g for ks, gs in zip(table.index, table.progress) for k, g in zip(ks, gs) if g != 0 and not flat[k] > 0)
        raise InvalidGameError(f"an action with task progress G={g:g} must last > 0 s (Eq. 12 divides by it)")


def _check(iteration: Iteration, metrics: MetricSet, utility: UtilityFunction) -> None:
    from hrcopt.core.checker import check_iteration  # the checker imports this module

    check_iteration(iteration, metrics, utility)


@dataclass(frozen=True)
class UtilityFunction:
    """f_u of Eq. 7: from the iteration's constraints {G} and a metric set ({M}, {R}, {eps}),
    the utility profile (U)_A^k of every action profile. ``form(t_a, G, R, t)`` combines the
    parts for one action; the default is Eq. 12.

    :meth:`utility_table` is the hot path: the utilities of every profile as one tuple, cached
    per (form, the iteration's agents, constraint, order and t, the quantities its rules
    read, the rules as they stand in the iteration): a robot computes them once however many
    turns it plays, and a C3 robot (Eq. 14) shares the table of C1 or C2."""

    form: UtilityForm = time_scaled_utility

    def __post_init__(self) -> None:
        object.__setattr__(self, "_hash", hash((type(self), self.form)))

    def __hash__(self) -> int:  # computed once: it is part of every cache key of the hot path
        return self._hash  # type: ignore[attr-defined]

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

    def utility_table(self, iteration: Iteration, metrics: MetricSet) -> UtilityTable:
        """(U_{A_1}, ..., U_{A_n}) of every action profile, in the order of
        :class:`ProfileTable` (Eq. 7; cached, see the class docstring; the iteration object
        remembers its table, :meth:`Iteration.memo`)."""
        return iteration.memo(("utilities", self, metrics), lambda: self._shared_table(iteration, metrics))

    def _shared_table(self, iteration: Iteration, metrics: MetricSet) -> UtilityTable:
        rules = metrics.rules_in(iteration)
        key = (self.form, iteration.structure, iteration.iteration_time, _read_quantities(iteration, rules), rules)
        try:
            found = UTILITY_TABLES.get(key)
        except TypeError:  # a rule that cannot be hashed (a snapshot: see WeightedReward) keys by its contents
            key = (*key[:-1], tuple((w, value_key(r)) for w, r in rules))
            found = UTILITY_TABLES.get(key)
        if found is None:
            found = UTILITY_TABLES.put(key, self._checked_table(iteration, metrics, rules))
        return found

    def _checked_table(self, iteration: Iteration, metrics: MetricSet, rules: tuple[tuple[float, Any], ...]) -> UtilityTable:
        """Eq. 7 over every profile (:meth:`checked_rows`; a table of more than
        :data:`PLAIN_PYTHON_PROFILES` profiles whose rules all give their ``rewards`` over
        arrays, a rule at a time: the same numbers, in the same order of operations; a rule
        asked profile by profile is asked within :meth:`rows`, the arrays would only add their
        conversions), checked as :meth:`checked_rows` checks it."""
        profiles = ProfileTable.of(iteration)
        if len(profiles.profiles) <= PLAIN_PYTHON_PROFILES or any(getattr(rule, "rewards", None) is None for _, rule in rules):
            return UtilityTable(self.checked_rows(iteration, metrics, rules, profiles, range(len(profiles.profiles))))
        flat = [t for durations in iteration.durations for t in durations]
        return self._checked(iteration, metrics, profiles, lambda: self._array_table(iteration, rules, profiles, flat))

    def checked_rows(self, iteration: Iteration, metrics: MetricSet, rules: tuple[tuple[float, Any], ...], table: ProfileTable,
                     profiles: range) -> list[tuple[float, ...]]:
        """:meth:`rows` of the ``profiles`` (positions in the iteration's :class:`ProfileTable`
        ``table``), checked: a G outside {-1, 0, 1} in any profile of the table, a progressing
        action of 0 s in any, a reward or utility of these profiles that is not a finite number
        raise InvalidGameError listing every problem of the iteration
        (:func:`hrcopt.core.checker.check_iteration`, the checker a scenario file passes), for a
        task written in Python as for a file."""
        flat = [t for durations in iteration.durations for t in durations]

        def compute() -> list[tuple[float, ...]]:
            if self.form is time_scaled_utility:
                _moving_without_time(table, flat)
            return self.rows(iteration, rules, table, flat, profiles)

        return self._checked(iteration, metrics, table, compute)

    def compiled_rows(self, table: ProfileTable, rules: tuple[tuple[float, Any], ...],
                      profiles: range) -> Callable[[Iteration], list[tuple[float, ...]] | None] | None:
        """:meth:`checked_rows` of the ``profiles`` as a function of the iteration, made once per
        table, rules and profiles: Eq. 12's U = G R t / t_a with R = sum_m eps_m R_m from each
        rule's ``duration_rewards`` (:class:`RewardRule`), the same numbers in the same order of
        operations as :meth:`rows`, and no rule object asked per call. None when the form is
        not Eq. 12 or a rule has no ``duration_rewards``. The function returns None, and the
        caller computes :meth:`checked_rows` (its error, its checker), when a check of
        :meth:`checked_rows` would look further: a G off {-1, 0, 1}, a progressing action of
        0 s, a value that is not finite."""
        if self.form is not time_scaled_utility or not table.on_scale:
            return None
        programs = []
        for weight, rule in rules:
            make = getattr(rule, "duration_rewards", None)
            program = make(table, profiles) if make is not None else None
            if program is None:
                return None
            programs.append((weight, program))
        moving = tuple(sorted(table.moving_slots))
        width = len(table.action_sets)
        # one (position among the cells, G, slot of the action's duration) per cell with G != 0
        cells = tuple((c, g, k) for c, (g, k) in enumerate(zip(itertools.chain.from_iterable(table.progress[p] for p in profiles),
                                                                itertools.chain.from_iterable(table.index[p] for p in profiles))) if g != 0)
        terms = [f"r{m}" for m in range(len(programs))]
        namespace: dict[str, Any] = {"isfinite": math.isfinite, **{f"P{m}": p for m, (_, p) in enumerate(programs)}}
        agents = [f"d{i}" for i in range(width)]  # every agent's durations, one after the other
        lines = ["def compute(iteration):", f"    {', '.join(agents)}, = iteration.durations",
                 f"    flat = {' + '.join(agents)}"]
        if moving:
            lines.append(f"    if {' or '.join(f'not flat[{k}] > 0' for k in moving)}:")
            lines.append("        return None")
        lines.append("    t = iteration.iteration_time")
        lines.extend(f"    {r} = P{m}(flat)" for m, r in enumerate(terms))
        single = len(programs) == 1 and programs[0][0] == 1.0  # R = 0 + R_1 (the paper's sets)
        value = {}
        for c, g, k in cells:
            if single:
                total = f"(0.0 + r0[{c}])"
            elif not programs:
                total = "1.0"
            else:  # sum(eps_m R_m) as rows sums it: 0 + eps_1 R_1 + ...
                total = "0.0"
                for (w, _), r in zip(programs, terms):
                    total = f"({total} + {f'{r}[{c}]' if w == 1.0 else f'{w!r} * {r}[{c}]'})"
            value[c] = f"v{c}"
            lines.append(f"    v{c} = {float(g)!r} * {total} * t / flat[{k}]")
        if cells:  # a value not finite (or a sum too large: the checked path decides)
            lines.append(f"    if not isfinite({' + '.join(value.values())}):")
            lines.append("        return None")
        rows = [f"({', '.join(value.get(p * width + i, '0.0') for i in range(width))},)" for p in range(len(profiles))]
        lines.append(f"    return [{', '.join(rows)}]")
        return generated.function("compute", lines, namespace)

    def _checked(self, iteration: Iteration, metrics: MetricSet, table: ProfileTable, compute: Callable[[], Any]) -> Any:
        """``compute()`` (utility rows, or a table), checked: if it raises InvalidGameError, or
        some G of ``table`` is off {-1, 0, 1}, or a value it gives is not finite, the iteration's
        checker (:func:`_check`) raises the error listing every problem (a compute that raised
        for a problem the checker does not name raises as it did)."""
        try:
            rows = compute()
        except InvalidGameError:
            _check(iteration, metrics, self)
            raise
        if not table.on_scale or not all(map(math.isfinite, itertools.chain.from_iterable(rows))):
            _check(iteration, metrics, self)
        return rows

    def rows(self, iteration: Iteration, rules: tuple[tuple[float, Any], ...], table: ProfileTable, flat: list[float],
             profiles: range) -> list[tuple[float, ...]]:
        """Eq. 7 in plain Python for the ``profiles`` (positions in ``table``) of the iteration
        whose action durations, one agent after the other, are ``flat``: R = sum_m eps_m R_m
        (``rules`` as they stand in the iteration, :meth:`MetricSet.rules_in`), then the form
        (with Eq. 12, U = G R t / t_a where G != 0 and 0 elsewhere; a rule is not asked where
        G = 0). Eq. 12's check that no progressing action lasts 0 s is the caller's
        (:func:`_moving_without_time`)."""
        form, t = self.form, iteration.iteration_time
        eq_12 = form is time_scaled_utility
        n = range(len(table.action_sets))
        terms = [(w, rule.reward) for w, rule in rules]
        one = terms[0][1] if len(terms) == 1 and terms[0][0] == 1.0 else None  # R = 0 + R_1 (the paper's sets)
        out = []
        all_profiles, all_progress, all_index = table.profiles, table.progress, table.index
        for p in profiles:
            profile, gs, ks = all_profiles[p], all_progress[p], all_index[p]
            row = []
            for i in n:
                g = gs[i]
                if eq_12 and g == 0:
                    row.append(0.0)
                    continue
                if one is not None:
                    r = 0.0 + one(profile, i, gs, iteration)
                else:
                    r = 0.0 if terms else 1.0  # sum(eps_m R_m) as Python sums it: 0 + eps_1 R_1 + ... (0 + -0.0 is 0.0)
                    for w, reward in terms:
                        x = reward(profile, i, gs, iteration)
                        r = r + (x if w == 1.0 else w * x)
                row.append(g * r * t / flat[ks[i]] if eq_12 else float(form(flat[ks[i]], g, r, t)))
            out.append(tuple(row))
        return out

    def _array_table(self, iteration: Iteration, rules: tuple[tuple[float, Any], ...], table: ProfileTable,
                     flat: list[float]) -> UtilityTable:
        """:meth:`rows` of every profile over arrays, a rule at a time (each rule's
        ``rewards``)."""
        form, t = self.form, iteration.iteration_time
        G = table.G
        durations = np.array(flat)[table.slots]
        eq_12 = form is time_scaled_utility
        if rules:  # sum(eps_m R_m) as Python sums it: 0 + eps_1 R_1 + ... (0 + -0.0 is 0.0)
            reward: Any = 0.0
            for w, rule in rules:
                term = np.asarray(rule.rewards(table, durations, iteration), dtype=float).reshape(G.shape)  # R, (profiles, agents)
                reward = reward + (term if w == 1.0 else w * term)
        else:
            reward = np.ones(G.shape)
        if eq_12:
            _moving_without_time(table, flat)
            values = np.divide(G * reward * t, durations, out=np.zeros(G.shape), where=table.moving)
        else:
            n = G.shape[1]
            d, progress, r = durations.tolist(), table.progress, reward.tolist()
            values = np.array([[float(form(d[p][i], progress[p][i], r[p][i], t)) for i in range(n)] for p in range(len(progress))],
                              dtype=float).reshape(G.shape)
        return UtilityTable(map(tuple, values.tolist()))

    def utility_profile(self, iteration: Iteration, metrics: MetricSet) -> UtilityProfile:
        """(U)_A^k = f_u({M}, {G}, {R}, {eps}) (Eq. 7) over every action profile of {A}^k."""
        table = ProfileTable.of(iteration)
        return UtilityProfile(iteration.agent_names, table.action_sets, dict(zip(table.actions, self.utility_table(iteration, metrics))))
