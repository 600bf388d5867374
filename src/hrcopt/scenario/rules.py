"""The rules a scenario file writes as data, and the small interpreter that evaluates them.

Everything a file says about what happens is a list of *cases*: a value and the conditions
under which it applies (all must hold; the first case that holds wins, a default otherwise).
A condition is ``left op right``, ``op`` one of :data:`OPERATORS`, each side a :class:`Term`:

* a number, or an action name (a literal);
* ``G(x)``, ``t(x)``, ``a(x)``, ``units(x)``: the task progress (Table 2), the duration
  t_{A_{i,a}}, the name and the task units (N_c of Eq. 15) of agent x's action in the action
  profile, x being ``self``, ``other`` (some other agent: the same one throughout a case, i'
  of Eq. 13), ``previous``, ``next`` or an agent's name;
* ``quantity(NAME)``: a named quantity the iteration carries (t_C1 of Eq. 15, say);
* the task's state: ``done`` (units done), ``remaining`` (units still to do) and
  ``flag(NAME)`` (1 when the flag is set, 0 otherwise).

Five kinds of rules are built from cases:

* :class:`ComparisonRule`, a reward rule {R} (Eq. 7): R of an agent's action in a profile
  (Eq. 13 and Eq. 14 are such rules); it lists the quantities it reads (``quantities``) and the
  action names it compares with (``action_names``);
* :class:`TableConstraint`, the task constraint {G} (Table 2): each action's G, possibly
  depending on the other agents' actions and on the state the iteration is played in;
* :class:`ActionEffect`, the effect of an action on the task's state (units done up or down,
  flags set or cleared), possibly depending on the state;
* :class:`StateTest`, conditions on the state alone: when an action is legal, when the task is
  complete;
* :class:`MoveMeasure`, a metric {M} the file declares (``[metrics.NAME]``): per iteration the
  count, the total duration or the task units of the moves for which a case holds, over a game
  the sum of its iterations' values (an additive metric, a stage cost of Eq. 8) or the largest.

A file is parsed and checked into these objects, never evaluated as code
(:mod:`hrcopt.scenario.reader`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from hrcopt.core.agents import Agent
from hrcopt.core.memo import Immutable
from hrcopt.core.profiles import ActionProfile
from hrcopt.core.records import GameRecord, IterationRecord
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import Quantity

OPERATORS = ("<", "<=", ">", ">=", "==", "!=")
SUBJECTS = ("self", "other", "previous", "next")
#: Terms that read one agent's action in the profile.
AGENT_TERMS = ("G", "t", "a", "units")
#: Terms that read the task's state.
STATE_TERMS = ("done", "remaining", "flag")
NUMERIC_TERMS = ("number", "G", "t", "units", "quantity", "done", "remaining", "flag")


@dataclass(frozen=True)
class Term:
    """One side of a condition: ``kind`` is ``number`` or ``literal`` (an action name, in
    ``value``), an agent term (``G``, ``t``, ``a``, ``units`` of the agent ``subject``),
    ``quantity`` (named ``subject``), or a state term (``done``, ``remaining``, ``flag`` named
    ``subject``)."""

    kind: str
    subject: str = ""
    value: float | str | None = None

    @property
    def is_numeric(self) -> bool:
        return self.kind in NUMERIC_TERMS

    @property
    def reads_state(self) -> bool:
        return self.kind in STATE_TERMS

    def __str__(self) -> str:
        if self.kind in ("number", "literal"):
            return repr(self.value) if self.kind == "literal" else f"{self.value:g}"  # type: ignore[str-format]
        if self.kind in ("done", "remaining"):
            return self.kind
        return f"{self.kind}({self.subject})"


@dataclass(frozen=True)
class Condition:
    """``left op right``."""

    left: Term
    op: str
    right: Term

    @property
    def terms(self) -> tuple[Term, Term]:
        return (self.left, self.right)


@dataclass(frozen=True)
class Case:
    """``value`` applies when every condition holds (an empty list always holds). The value is
    a number (a reward, a task progress G) or an :class:`Effect`."""

    value: Any
    when: tuple[Condition, ...] = ()

    @property
    def uses_other(self) -> bool:
        return any(t.kind in AGENT_TERMS and t.subject == "other" for c in self.when for t in c.terms)

    @property
    def reads_state(self) -> bool:
        return any(t.reads_state for c in self.when for t in c.terms)

    def terms(self) -> tuple[Term, ...]:
        return tuple(t for c in self.when for t in c.terms)


# ---------------------------------------------------------------------------------------------
# The interpreter


@dataclass(frozen=True)
class Situation:
    """What a condition is evaluated in: the agents (their actions' durations and units), the
    action profile played (possibly partial: the agents who acted so far), the agent the value
    is for (``self``) and the one ``other`` stands for, the task progress of every agent's
    action (reward rules only), the iteration (its quantities) and the task's state."""

    agents: tuple[Agent, ...]
    profile: ActionProfile | None = None
    agent: int | None = None
    other: int | None = None
    progress: tuple[float, ...] | None = None
    iteration: Iteration | None = None
    state: Any = None


class _Missing(Exception):
    """The term names an agent that has not acted here (no previous agent for the first one,
    the agents after a completing action)."""


def _index(term: Term, at: Situation) -> int:
    profile = at.profile
    if profile is None or at.agent is None:
        raise _Missing
    n = len(profile.actions)
    s = term.subject
    if s == "self":
        k = at.agent
    elif s == "other":
        if at.other is None:
            raise _Missing
        k = at.other
    elif s == "previous":
        k = at.agent - 1
    elif s == "next":
        k = at.agent + 1
    else:
        try:
            k = profile.agents.index(s)
        except ValueError:
            raise _Missing from None
    if not 0 <= k < n:
        raise _Missing
    return k


def term_value(term: Term, at: Situation) -> float | str:
    """The value of ``term`` in ``at`` (raises _Missing for an agent that has not acted)."""
    kind = term.kind
    if kind in ("number", "literal"):
        assert term.value is not None
        return term.value
    if kind == "quantity":
        assert at.iteration is not None, "quantity(...) is read only by reward rules, which get the iteration"
        return at.iteration.quantity(term.subject)
    if kind in STATE_TERMS:
        state = at.state
        assert state is not None, "state terms are refused where no state is known when the file is read"
        if kind == "done":
            return float(state.done)
        if kind == "remaining":
            return float(state.remaining)
        return 1.0 if state.flag(term.subject) else 0.0
    i = _index(term, at)
    action = at.profile.actions[i]  # type: ignore[union-attr]
    if kind == "a":
        return action
    if kind == "G":
        assert at.progress is not None, "G(...) is refused outside reward rules when the file is read"
        return at.progress[i]
    chosen = at.agents[i].action(action)
    return chosen.duration if kind == "t" else chosen.units


def compare(left: float | str, op: str, right: float | str) -> bool:
    if op == "==":
        return left == right
    if op == "!=":
        return left != right
    if op == "<":
        return left < right  # type: ignore[operator]
    if op == "<=":
        return left <= right  # type: ignore[operator]
    if op == ">":
        return left > right  # type: ignore[operator]
    return left >= right  # type: ignore[operator]


def holds(when: Sequence[Condition], at: Situation) -> bool:
    """Every condition holds (a condition on an agent that has not acted does not)."""
    try:
        return all(compare(term_value(c.left, at), c.op, term_value(c.right, at)) for c in when)
    except _Missing:
        return False


def first_case(cases: Sequence[Case], default: Any, at: Situation) -> Any:
    """The value of the first case that holds, ``default`` when none does. A case that names
    ``other`` holds when it holds for some agent other than ``self``."""
    for case in cases:
        if case.uses_other:
            n = len(at.profile.actions) if at.profile is not None else 0
            if any(holds(case.when, replace(at, other=j)) for j in range(n) if j != at.agent):
                return case.value
        elif holds(case.when, at):
            return case.value
    return default


# ---------------------------------------------------------------------------------------------
# Reward rules {R} and the task constraint {G}


@dataclass(frozen=True, eq=False)
class ComparisonRule(Immutable):
    """A reward rule {R} written as data: R_{A_{i,a}} is the value of the first case whose
    conditions hold for agent i in the profile, ``default`` when none does. Eq. 13 and Eq. 14
    are such rules. ``quantities``: the Quantity objects of the names it reads with
    ``quantity(NAME)`` (the robot computes them, :attr:`~hrcopt.core.utility.MetricSet.quantities`)."""

    cases: tuple[Case, ...]
    default: float = 1.0
    quantities: tuple[Quantity, ...] = ()

    def __post_init__(self) -> None:  # its own tuples: immutable by construction (a snapshot is itself)
        object.__setattr__(self, "cases", tuple(self.cases))
        object.__setattr__(self, "quantities", tuple(self.quantities))

    @property
    def action_names(self) -> tuple[str, ...]:
        """The action names the rule's conditions compare with."""
        return tuple(dict.fromkeys(t.value for c in self.cases for t in c.terms()  # type: ignore[misc]
                                   if t.kind == "literal"))

    @property
    def quantity_names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t.subject for c in self.cases for t in c.terms() if t.kind == "quantity"))

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        at = Situation(iteration.agents, profile, agent, None, progress, iteration, iteration.state)
        return float(first_case(self.cases, self.default, at))


@dataclass(frozen=True, eq=False)
class TableConstraint(Immutable):
    """The task constraint {G} written as data (Table 2): the G of each (agent, action) is the
    value of the first of its cases that holds (conditions on the other agents' actions and,
    for a multi-turn task, on the state the iteration is played in), its ``progress``
    otherwise. ``bound(state)`` is the constraint of the iteration played in a state: the
    constraint itself when no case reads the state, so that the iterations of all states are
    equal, as the paper's are (Sec. 5.1.2)."""

    agents: tuple[Agent, ...]
    progress: Mapping[tuple[str, str], float]
    cases: Mapping[tuple[str, str], tuple[Case, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:  # its own copies: immutable by construction (a snapshot is itself)
        object.__setattr__(self, "agents", tuple(self.agents))
        object.__setattr__(self, "progress", dict(self.progress))
        object.__setattr__(self, "cases", {k: tuple(v) for k, v in self.cases.items()})

    @property
    def reads_state(self) -> bool:
        return any(c.reads_state for cases in self.cases.values() for c in cases)

    def bound(self, state: Any) -> TableConstraint | StateConstraint:
        return StateConstraint(self, state) if self.reads_state else self

    def progress_in(self, profile: ActionProfile, agent: int, state: Any) -> float:
        """G of agent ``agent``'s action in ``profile``, the iteration played in ``state``."""
        key = (profile.agents[agent], profile.actions[agent])
        cases = self.cases.get(key, ())
        if not cases:
            return self.progress[key]
        return float(first_case(cases, self.progress[key], Situation(self.agents, profile, agent, state=state)))

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return self.progress_in(profile, agent, None)


@dataclass(frozen=True)
class StateConstraint:
    """A :class:`TableConstraint` whose cases read the state, bound to the state its iteration
    is played in (equal for equal states)."""

    table: TableConstraint
    state: Any

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return self.table.progress_in(profile, agent, self.state)


# ---------------------------------------------------------------------------------------------
# The task's state: effects of actions, legality, completion


@dataclass(frozen=True)
class Effect:
    """What an action does to the task's state: ``done`` units more (or fewer: a regression),
    the flags it sets and those it clears. Units done stay within 0..units."""

    done: int = 0
    set: frozenset[str] = frozenset()
    clear: frozenset[str] = frozenset()

    def apply(self, done: int, flags: frozenset[str], units: int) -> tuple[int, frozenset[str]]:
        return min(max(done + self.done, 0), units), (flags - self.clear) | self.set


NO_EFFECT = Effect()


@dataclass(frozen=True)
class ActionEffect:
    """The effect of one action: the first case (conditions on the state) that holds, else
    ``default``."""

    default: Effect = NO_EFFECT
    cases: tuple[Case, ...] = ()

    def effect(self, state: Any) -> Effect:
        return first_case(self.cases, self.default, Situation((), state=state))


@dataclass(frozen=True)
class StateTest:
    """Conditions on the task's state (all must hold): when an action is legal, when the task
    is complete."""

    when: tuple[Condition, ...] = ()

    def __call__(self, state: Any) -> bool:
        return holds(self.when, Situation((), state=state))


# ---------------------------------------------------------------------------------------------
# Metrics declared by a file


#: What a declared metric adds up for each matching move: 1, its duration t (s), its task units.
MEASURED = ("count", "duration", "units")
#: How a declared metric's iteration values make a game's: their sum (additive) or the largest.
OVER_ITERATIONS = ("sum", "max")


@dataclass(frozen=True)
class MoveMeasure:
    """A performance metric M measured on the moves of an iteration (a scenario file's
    ``[metrics.NAME]``): each move of an agent of ``counted`` for which some case holds (no
    cases: every such move) adds 1 (``of = "count"``), its duration t_{A_{i,a}}
    (``"duration"``) or its task units N_c (``"units"``). The conditions read the iteration's
    action profile, ``self`` being the move's agent (the agents after a completing action have
    not acted). A game's value is the sum of its iterations' (``over = "sum"``: the metric adds
    up over iterations) or the largest (``"max"``)."""

    agents: tuple[Agent, ...]
    counted: tuple[str, ...]
    cases: tuple[Case, ...] = ()
    of: str = "count"
    over: str = "sum"

    def iteration_value(self, record: IterationRecord) -> float:
        """The metric on one iteration's moves."""
        by_name = {a.name: a for a in self.agents}
        moves = record.moves
        profile = ActionProfile(tuple(m.agent for m in moves), tuple(m.action for m in moves))
        agents = tuple(by_name[m.agent] for m in moves)
        progress = tuple(m.progress for m in moves)
        total = 0.0
        for k, move in enumerate(moves):
            if move.agent not in self.counted:
                continue
            if self.cases and not first_case(self.cases, False, Situation(agents, profile, k, None, progress)):
                continue
            total += 1.0 if self.of == "count" else move.duration if self.of == "duration" else move.units
        return total

    def __call__(self, record: GameRecord) -> float:
        values = [self.iteration_value(it) for it in record.iterations]
        if self.over == "sum":
            return float(sum(values))
        return float(max(values, default=0.0))


__all__ = ["AGENT_TERMS", "ActionEffect", "Case", "ComparisonRule", "Condition", "Effect", "MEASURED", "MoveMeasure",
           "NO_EFFECT", "OPERATORS", "OVER_ITERATIONS", "STATE_TERMS", "SUBJECTS", "Situation", "StateConstraint", "StateTest", "TableConstraint", "Term", "compare", "first_case",
           "holds", "term_value"]
