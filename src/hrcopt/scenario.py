"""Scenario files: a task, its metrics and its decision function written as data (TOML).

A scenario file says everything Eq. 6 and Eq. 7 need, without Python:

* the agents {N} in their order, ``sequential`` or ``simultaneous``, each with its feasible
  actions {A_i} (Eq. 4): a name, a duration t_{A_{i,a}}, a task progress G (Table 2), possibly
  depending on the other agents' actions, and the task units it completes (N_c of Eq. 15);
* the metric sets ({M}, {R}, {eps}): each term names its metrics (from the catalogue of
  :mod:`hrcopt.metrics`), a weight eps and a reward rule: a catalogue rule by name
  (``faster-agent-yields`` is Eq. 13, ...) or a *comparison table*;
* named quantities the rules may read: numbers, or the expected time per task unit of a metric
  set (Eq. 15, which is how C3 chooses between C1 and C2);
* the human's behaviour (action probabilities, Sec. 5.4.1), the method M and strategy S by
  name (Eq. 6), the agents whose actions the robot observes before deciding.

Reward rules and constraints are data, never code: a comparison table is a list of cases,
each a value and the conditions under which it applies (all must hold), each condition a
table ``{left = ..., op = ..., right = ...}`` whose sides are numbers, action names, or terms
``G(x)``, ``t(x)``, ``a(x)`` (progress, duration, action name of agent x, where x is ``self``,
``other`` (some other agent: the same one throughout a case), ``previous``, ``next`` or an
agent's name) or ``quantity(NAME)``. Eq. 13 reads::

    [metric_sets.C2.terms.rule]
    default = 1
    cases = [{ value = -1, when = [
        { left = "G(self)", op = ">", right = 0 },
        { left = "G(other)", op = "==", right = 1 },
        { left = "t(other)", op = "<", right = "t(self)" } ] }]

The file is validated when it is read: every error is a :class:`~hrcopt.errors.ScenarioError`
whose message names the file, the key and what was expected. ``load_scenario(path)`` reads a
file, ``parse_scenario(document, source)`` an already-parsed TOML document.
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from hrcopt.core import Action, ActionProfile, Agent, DecisionFunction, Iteration, MetricSet, WeightedReward
from hrcopt.errors import HrcoptError, ScenarioError
from hrcopt.metrics import CATALOGUE, REWARD_RULES, reward_rule

SCENARIO_DIR = Path(__file__).parent / "data" / "scenarios"

OPERATORS = ("<", "<=", ">", ">=", "==", "!=")
SUBJECTS = ("self", "other", "previous", "next")
_TERM = re.compile(r"^\s*(G|t|a|units)\(\s*([A-Za-z_][A-Za-z0-9_\-]*)\s*\)\s*$")
_QUANTITY = re.compile(r"^\s*quantity\(\s*([A-Za-z_][A-Za-z0-9_]*)\s*\)\s*$")
ROUND_TIME_PER_UNIT = 4  # Eq. 15 as the authors' code computes it (rounded to 4 decimals)


# ---------------------------------------------------------------------------------------------
# Comparison rules: conditions over named quantities, evaluated by a small interpreter.


@dataclass(frozen=True)
class Term:
    """One side of a condition: ``kind`` is ``number``, ``literal`` (an action name), ``G``,
    ``t``, ``a``, ``units`` (of agent ``subject``) or ``quantity`` (named ``subject``)."""

    kind: str
    subject: str = ""
    value: float | str | None = None

    @property
    def is_numeric(self) -> bool:
        return self.kind in ("number", "G", "t", "units", "quantity")


@dataclass(frozen=True)
class Condition:
    """``left op right``."""

    left: Term
    op: str
    right: Term


@dataclass(frozen=True)
class Case:
    """``value`` applies when every condition holds (an empty list always holds)."""

    value: float
    when: tuple[Condition, ...]

    @property
    def uses_other(self) -> bool:
        return any(t.kind in ("G", "t", "a", "units") and t.subject == "other" for c in self.when for t in (c.left, c.right))


def _compare(left: float | str, op: str, right: float | str) -> bool:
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


@dataclass(frozen=True)
class _Context:
    profile: ActionProfile
    agent: int
    other: int | None
    progress: tuple[float, ...] | None
    iteration: Iteration
    units: Mapping[tuple[str, str], float]


class _Missing(Exception):
    """The term names an agent that does not exist here (no previous agent for the first)."""


def _index(term: Term, ctx: _Context) -> int:
    n = len(ctx.profile.actions)
    s = term.subject
    if s == "self":
        return ctx.agent
    if s == "other":
        assert ctx.other is not None
        return ctx.other
    if s == "previous":
        if ctx.agent == 0:
            raise _Missing
        return ctx.agent - 1
    if s == "next":
        if ctx.agent + 1 >= n:
            raise _Missing
        return ctx.agent + 1
    return ctx.profile.agents.index(s)


def _value(term: Term, ctx: _Context) -> float | str:
    if term.kind in ("number", "literal"):
        assert term.value is not None
        return term.value
    if term.kind == "quantity":
        return ctx.iteration.quantity(term.subject)
    i = _index(term, ctx)
    action = ctx.profile.actions[i]
    if term.kind == "a":
        return action
    if term.kind == "t":
        return ctx.iteration.duration(i, action)
    if term.kind == "units":
        return ctx.units.get((ctx.profile.agents[i], action), 0.0)
    assert ctx.progress is not None, "G(...) is refused in progress cases when the file is read"
    return ctx.progress[i]


def _holds(case: Case, ctx: _Context) -> bool:
    try:
        return all(_compare(_value(c.left, ctx), c.op, _value(c.right, ctx)) for c in case.when)
    except _Missing:
        return False


def _first_case(cases: Sequence[Case], default: float, profile: ActionProfile, agent: int,
                progress: tuple[float, ...] | None, iteration: Iteration, units: Mapping[tuple[str, str], float]) -> float:
    for case in cases:
        if case.uses_other:
            others = [j for j in range(len(profile.actions)) if j != agent]
            if any(_holds(case, _Context(profile, agent, j, progress, iteration, units)) for j in others):
                return case.value
        elif _holds(case, _Context(profile, agent, None, progress, iteration, units)):
            return case.value
    return default


@dataclass(frozen=True)
class ComparisonRule:
    """A reward rule {R} written as data: R_{A_{i,a}} is the value of the first case whose
    conditions hold for agent i in the profile, ``default`` when none does. Eq. 13 and Eq. 14
    are such rules (see the module docstring)."""

    cases: tuple[Case, ...]
    default: float = 1.0
    units: Mapping[tuple[str, str], float] = field(default_factory=dict)

    @property
    def action_names(self) -> tuple[str, ...]:
        """The action names the rule's conditions compare with."""
        return tuple(dict.fromkeys(t.value for c in self.cases for w in c.when for t in (w.left, w.right)  # type: ignore[misc]
                                   if t.kind == "literal"))

    @property
    def quantity_names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t.subject for c in self.cases for w in c.when for t in (w.left, w.right) if t.kind == "quantity"))

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return _first_case(self.cases, self.default, profile, agent, progress, iteration, self.units)


@dataclass(frozen=True)
class TableConstraint:
    """The task constraint {G} written as data (Table 2): each action's progress G is the value
    of the first of its cases that holds (conditions on the other agents' actions), its
    ``progress`` otherwise. ``iteration`` is needed only for ``t(...)`` terms."""

    progress: Mapping[tuple[str, str], float]
    cases: Mapping[tuple[str, str], tuple[Case, ...]]
    units: Mapping[tuple[str, str], float]
    iteration_for_terms: Any = None

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        key = (profile.agents[agent], profile.actions[agent])
        cases = self.cases.get(key, ())
        if not cases:
            return self.progress[key]
        return _first_case(cases, self.progress[key], profile, agent, None, self.iteration_for_terms, self.units)


# ---------------------------------------------------------------------------------------------
# Reading and validating the TOML document.


class _Reader:
    """Typed access to the document; every failure names the file, the key, what was expected."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, expected: str, got: Any = None, *, show: bool = True) -> ScenarioError:
        got_text = f", got {got!r}" if show else ""
        return ScenarioError(_one_line(f"{self.source}: {key or '(top level)'}: expected {expected}{got_text}"))

    def table(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, "a table", _short(value))
        return value

    def keys(self, table: Mapping[str, Any], key: str, allowed: Sequence[str], required: Sequence[str] = ()) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(_join(key, k), f"one of the keys {', '.join(allowed)} (unknown key)", k)
        for k in required:
            if k not in table:
                raise self.fail(_join(key, k), "this key to be present (it is required)", show=False)

    def string(self, value: Any, key: str, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, "a non-empty string" + (f" (one of {', '.join(choices)})" if choices else ""), _short(value))
        if choices is not None and value not in choices:
            raise self.fail(key, f"one of {', '.join(choices)}", value)
        return value

    def number(self, value: Any, key: str, low: float | None = None, high: float | None = None,
               strict_low: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, "a number", _short(value))
        x = float(value)
        if not math.isfinite(x):
            raise self.fail(key, "a finite number", value)
        if low is not None and (x < low or (strict_low and x <= low)):
            raise self.fail(key, f"a number {'>' if strict_low else '>='} {low:g}", value)
        if high is not None and x > high:
            raise self.fail(key, f"a number <= {high:g}", value)
        return x

    def array(self, value: Any, key: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(key, "an array", _short(value))
        return value

    def integer(self, value: Any, key: str, low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise self.fail(key, f"an integer >= {low}", _short(value))
        return value


def _short(value: Any) -> Any:
    text = repr(value)
    return value if len(text) <= 60 else text[:57] + "..."


_BARE_KEY = re.compile(r"^[A-Za-z0-9_\-]+$")


def _join(key: str, sub: str | int) -> str:
    """The dotted path of a key, as TOML writes it (a key that is not bare is quoted)."""
    if isinstance(sub, int):
        return f"{key}[{sub}]"
    part = sub if _BARE_KEY.match(sub) else repr(sub)
    return f"{key}.{part}" if key else part


def _one_line(message: str) -> str:
    """Messages are printed on one line (the CLI's contract): control characters escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


@dataclass(frozen=True)
class QuantitySpec:
    """A named quantity: a number, or the expected time per task unit (Eq. 15) of a metric set."""

    name: str
    value: float | None = None
    time_per_unit_of: str | None = None


@dataclass(frozen=True)
class SimulationSpec:
    """The ``[simulation]`` table: a paired Monte Carlo run of the assembly task (Sec. 5.4):
    the puzzle's size, the number of games, the seed and the metric set of the baseline robot
    (C1 in the paper)."""

    cubes: int
    games: int
    seed: int
    baseline: str


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything Eq. 6 and 7 need. ``decide()`` applies d_{M,S};
    ``decisions()`` lists the decision after every combination of the observed agents' actions.
    Use :func:`load_scenario` / :func:`parse_scenario` to get one."""

    source: str
    name: str
    description: str
    agents: tuple[Agent, ...]
    order: str
    iteration_time: float
    constraint: TableConstraint
    metric_sets: Mapping[str, MetricSet]
    metrics: str
    method: str
    strategy: str
    behaviour: Mapping[str, Mapping[str, float]]
    quantity_specs: Mapping[str, QuantitySpec]
    observe: tuple[str, ...]
    units: Mapping[tuple[str, str], float]
    simulation: SimulationSpec | None = None
    needs: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    # -- the formalization ------------------------------------------------------------------
    def decision_function(self) -> DecisionFunction:
        """d_{M,S} (Eq. 6) with the file's method and strategy."""
        from hrcopt.methods import get_method
        from hrcopt.strategies import get_strategy

        return DecisionFunction(get_method(self.method), get_strategy(self.strategy))

    def metric_set(self, name: str | None = None) -> MetricSet:
        return self.metric_sets[name or self.metrics]

    def quantities(self, metric_set: str | None = None) -> dict[str, float]:
        """The named quantities the metric set's rules read (every quantity of the file when
        ``metric_set`` is None): numbers, or Eq. 15's expected time per task unit."""
        names = tuple(self.quantity_specs) if metric_set is None else self.needs.get(metric_set, ())
        return {q: self._quantity(q, ()) for q in names}

    def _quantity(self, name: str, stack: tuple[str, ...]) -> float:
        spec = self.quantity_specs[name]
        if spec.value is not None:
            return spec.value
        if name in stack:
            raise ScenarioError(
                f"{self.source}: quantities.{name}: expected quantities that do not depend on themselves; "
                f"cycle {' -> '.join(stack + (name,))}"
            )
        assert spec.time_per_unit_of is not None
        return self.expected_time_per_unit(spec.time_per_unit_of, stack + (name,))

    def iteration(self, metric_set: str | None = None, *, _stack: tuple[str, ...] = (), behaviour: bool = True) -> Iteration:
        """The iteration of the file (Eq. 3): agents, order, constraint, t, the quantities the
        metric set needs, and the humans' behaviour as chance nodes."""
        name = metric_set or self.metrics
        quantities = {q: self._quantity(q, _stack) for q in self.needs.get(name, ())}
        return Iteration(self.agents, self.constraint, self.iteration_time, self.order,  # type: ignore[arg-type]
                         quantities, self.behaviour if behaviour else {})

    def _solve(self, metric_set: str, given: Mapping[str, str] | None, stack: tuple[str, ...] = ()) -> Any:
        d = self.decision_function()
        iteration = self.iteration(metric_set, _stack=stack, behaviour=not given)
        return d.decide(iteration, self.metric_sets[metric_set], given)

    def decide(self, given: Mapping[str, str] | None = None, metric_set: str | None = None) -> Any:
        """(A)_opt^k = d_{M,S}((U)_A^k) (Eq. 6) given the observed actions."""
        return self._solve(metric_set or self.metrics, given)

    def observed_profiles(self) -> list[dict[str, str]]:
        """Every combination of actions of the observed agents (one empty combination if none)."""
        agents = [a for a in self.agents if a.name in self.observe]
        return [dict(zip([a.name for a in agents], combo)) for combo in itertools.product(*(a.action_names for a in agents))]

    def decisions(self, metric_set: str | None = None) -> list[tuple[dict[str, str], Any]]:
        """The decision after each combination of the observed agents' actions."""
        name = metric_set or self.metrics
        return [(given, self._solve(name, given or None)) for given in self.observed_profiles()]

    def profile_time(self, profile: ActionProfile) -> float:
        times = [self.agents[i].action(a).duration for i, a in enumerate(profile.actions)]
        return max(times) if self.order == "simultaneous" else sum(times)

    def profile_units(self, profile: ActionProfile) -> float:
        return sum(self.units.get((g, a), 0.0) for g, a in zip(profile.agents, profile.actions))

    def expected_time_per_unit(self, metric_set: str, stack: tuple[str, ...] = ()) -> float:
        """Eq. 15 for any task: t_C = sum_p P(p) T(p, r(p)) / sum_p P(p) N_c(p, r(p)) over the
        combinations p of the observed agents' actions, r(p) the decision of the metric set's
        d_{M,S} after p, T the profile's time and N_c the task units it completes; rounded to
        4 decimals as in the authors' code (inf when no unit is ever completed)."""
        if not self.observe:
            raise ScenarioError(
                f"{self.source}: quantities: expected 'observe' to name the agents whose actions Eq. 15 averages over"
            )
        time = units = 0.0
        for given in self.observed_profiles():
            p = math.prod(self.behaviour[g].get(a, 0.0) for g, a in given.items())
            if p == 0:
                continue
            solution = self._solve(metric_set, given, stack)
            if solution.profile is None:
                raise ScenarioError(_one_line(f"{self.source}: quantities: expected the decision of {metric_set!r} after "
                                              f"{given} to be a single action profile (Eq. 15), got a lottery"))
            time += p * self.profile_time(solution.profile)
            units += p * self.profile_units(solution.profile)
        if units <= 0:
            return float("inf")
        return round(time / units, ROUND_TIME_PER_UNIT)

    def with_behaviour(self, agent: str, probabilities: Mapping[str, float]) -> Scenario:
        """The same scenario with another action distribution for ``agent`` (validated)."""
        doc = {**self.behaviour, agent: dict(probabilities)}
        Iteration(self.agents, self.constraint, self.iteration_time, self.order, {}, doc)  # type: ignore[arg-type]
        return replace(self, behaviour=doc)

    # -- running ------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """What ``hrcopt run`` prints: the decisions (and the quantities used), as plain data.
        An error while deciding (a game with no pure equilibrium, say) is a ScenarioError
        naming the file."""
        try:
            return self._run()
        except ScenarioError:
            raise
        except HrcoptError as exc:
            raise ScenarioError(_one_line(f"{self.source}: scenario.strategy: expected a method and strategy that can "
                                          f"decide this game ({exc})")) from None

    def _run(self) -> dict[str, Any]:
        doc: dict[str, Any] = {
            "scenario": self.name, "source": self.source, "method": self.method, "strategy": self.strategy,
            "metrics": self.metrics, "order": self.order, "agents": [a.name for a in self.agents],
        }
        quantities = {q: self._quantity(q, ()) for q in self.needs.get(self.metrics, ())}
        if quantities:  # Eq. 15 is infinite when no task unit is ever completed: written "inf"
            doc["quantities"] = {q: (v if math.isfinite(v) else str(v)) for q, v in quantities.items()}
        rows = []
        for given, solution in self.decisions():
            row: dict[str, Any] = {"given": given}
            row.update(solution_document(solution))
            if not all(math.isfinite(u) for u in row["utilities"]):
                raise ScenarioError(
                    f"{self.source}: agents: expected durations and scenario.iteration_time whose utilities "
                    f"t G R / t_a (Eq. 12) are finite, got {row['utilities']} after {given}"
                )
            rows.append(row)
        doc["decisions"] = rows
        if self.simulation is not None:
            doc["simulation"] = self.simulate()
        return doc

    def simulate(self) -> dict[str, Any]:
        """The ``[simulation]`` run: the paired Monte Carlo of Sec. 5.4 (:mod:`hrcopt.sim`) of
        this file's robot (its reactions to g, w, b) against the baseline metric set's robot,
        with the file's durations and human behaviour, seeded by ``seed``. With the same seed
        the shipped C3 file gives exactly the built-in C3-against-C1 point."""
        spec = self.simulation
        if spec is None:
            raise ScenarioError(f"{self.source}: simulation: expected a [simulation] table (cubes, games, seed)")
        from hrcopt.humans import HumanModel
        from hrcopt.sim.points import simulate_point
        from hrcopt.tasks.assembly import Durations
        from hrcopt.tasks.assembly.simulation import ReactionPolicy

        human, robot = self.agents
        durations = Durations(tuple(human.action(a).duration for a in ("g", "w", "b")),
                              tuple(robot.action(a).duration for a in ("g", "w", "c")))
        p = self.behaviour[human.name]
        model = HumanModel(p.get("g", 0.0), p.get("w", 0.0))
        policy = ReactionPolicy.from_reactions(self.reactions(), spec.cubes, self.metrics)
        baseline = ReactionPolicy.from_reactions(self.reactions(spec.baseline), spec.cubes, spec.baseline)
        result = simulate_point(spec.cubes, durations, model, spec.games, spec.seed, policy, baseline)
        return {"cubes": spec.cubes, "games": spec.games, "seed": spec.seed, "policy": self.metrics,
                "baseline": spec.baseline, **result.row()}

    def reactions(self, metric_set: str | None = None) -> dict[str, str]:
        """For a human-then-robot scenario: the robot's reaction to each human action."""
        if len(self.agents) != 2 or self.observe != (self.agents[0].name,):
            raise ScenarioError(f"{self.source}: agents: expected a human observed by a robot for a reaction table")
        return {given[self.agents[0].name]: solution.profile[self.agents[1].name] for given, solution in self.decisions(metric_set)}


def solution_document(solution: Any) -> dict[str, Any]:
    """A strategy's Solution as plain data."""
    doc: dict[str, Any] = {"strategy": solution.strategy}
    doc["profile"] = solution.profile.as_dict() if solution.profile is not None else None
    doc["utilities"] = [round(float(u), 9) for u in solution.utilities]
    doc["alternatives"] = [p.as_dict() for p in solution.alternatives]
    mixed = getattr(solution, "mixed", None)
    if mixed:
        doc["mixed"] = [
            {"probabilities": {agent: dict(zip(labels, [round(float(x), 9) for x in probs])) for agent, labels, probs in eq.rows()},
             "utilities": [round(float(u), 9) for u in eq.utilities]}
            for eq in mixed
        ]
    return doc


def _term(reader: _Reader, value: Any, key: str, agents: Sequence[str], allow_g: bool) -> Term:
    if isinstance(value, bool):
        raise reader.fail(key, "a number, an action name, or a term G(x), t(x), a(x), units(x), quantity(NAME)", value)
    if isinstance(value, (int, float)):
        return Term("number", value=reader.number(value, key))
    if not isinstance(value, str) or not value.strip():
        raise reader.fail(key, "a number, an action name, or a term G(x), t(x), a(x), units(x), quantity(NAME)", _short(value))
    m = _TERM.match(value)
    if m:
        kind, subject = m.groups()
        if subject not in SUBJECTS and subject not in agents:
            raise reader.fail(key, f"a term whose agent is one of {', '.join(SUBJECTS + tuple(agents))}", value)
        if kind == "G" and not allow_g:
            raise reader.fail(key, "no G(...) term in a progress case (G is what the case defines); use a(x) or t(x)", value)
        return Term(kind, subject)
    m = _QUANTITY.match(value)
    if m:
        return Term("quantity", m.group(1))
    if "(" in value or ")" in value:
        raise reader.fail(key, "a term G(x), t(x), a(x), units(x) or quantity(NAME) (x: self, other, previous, next or an agent)", value)
    return Term("literal", value=value)


def _condition(reader: _Reader, value: Any, key: str, agents: Sequence[str], allow_g: bool) -> Condition:
    table = reader.table(value, key)
    reader.keys(table, key, ("left", "op", "right"), ("left", "op", "right"))
    op = reader.string(table["op"], _join(key, "op"), OPERATORS)
    left = _term(reader, table["left"], _join(key, "left"), agents, allow_g)
    right = _term(reader, table["right"], _join(key, "right"), agents, allow_g)
    if left.is_numeric != right.is_numeric:
        raise reader.fail(key, "both sides numbers (G, t, units, quantity, numbers) or both action names (a(x), names)",
                          f"{table['left']!r} {op} {table['right']!r}")
    if left.kind == right.kind == "literal":
        raise reader.fail(key, "at least one side to be a term such as a(previous)", f"{table['left']!r} {op} {table['right']!r}")
    if not left.is_numeric and op not in ("==", "!="):
        raise reader.fail(_join(key, "op"), "== or != when comparing action names", op)
    return Condition(left, op, right)


def _cases(reader: _Reader, value: Any, key: str, agents: Sequence[str], allow_g: bool) -> tuple[Case, ...]:
    out = []
    for k, item in enumerate(reader.array(value, key)):
        ck = _join(key, k)
        table = reader.table(item, ck)
        reader.keys(table, ck, ("value", "when"), ("value",))
        when = reader.array(table.get("when", []), _join(ck, "when"))
        conditions = tuple(_condition(reader, c, _join(_join(ck, "when"), j), agents, allow_g) for j, c in enumerate(when))
        out.append(Case(reader.number(table["value"], _join(ck, "value")), conditions))
    return tuple(out)


TOP_KEYS = ("scenario", "agents", "metric_sets", "quantities", "behaviour", "simulation")
SCENARIO_KEYS = ("name", "description", "order", "iteration_time", "method", "strategy", "metrics", "observe")
AGENT_KEYS = ("name", "kind", "actions")
ACTION_KEYS = ("name", "duration", "progress", "progress_cases", "units", "description")
TERM_KEYS = ("metrics", "weight", "rule", "parameters")


def parse_scenario(document: Any, source: str = "<scenario>") -> Scenario:
    """Validate a parsed TOML document and build the :class:`Scenario`."""
    try:
        return _parse(document, source)
    except ScenarioError:
        raise
    except HrcoptError as exc:  # a check of the core types: still name the file
        raise ScenarioError(_one_line(f"{source}: agents: expected a valid task ({exc})")) from None


def _parse(document: Any, source: str) -> Scenario:
    from hrcopt.methods import METHODS
    from hrcopt.strategies import STRATEGIES

    r = _Reader(source)
    doc = r.table(document, "")
    r.keys(doc, "", TOP_KEYS, ("scenario", "agents", "metric_sets"))
    head = r.table(doc["scenario"], "scenario")
    r.keys(head, "scenario", SCENARIO_KEYS, ("name", "iteration_time", "method", "strategy", "metrics"))
    name = r.string(head["name"], "scenario.name")
    description = head.get("description", "")
    if not isinstance(description, str):
        raise r.fail("scenario.description", "a string", _short(description))
    order = r.string(head.get("order", "sequential"), "scenario.order", ("sequential", "simultaneous"))
    iteration_time = r.number(head["iteration_time"], "scenario.iteration_time", 0.0, strict_low=True)
    method = r.string(head["method"], "scenario.method", tuple(sorted(METHODS)))
    strategy = r.string(head["strategy"], "scenario.strategy", tuple(sorted(STRATEGIES)))
    if method == "pief" and order != "sequential":
        raise r.fail("scenario.method", "a method for simultaneous moves ('normal-form'): PIEF needs agents acting in sequence", method)
    if strategy == "spe" and method != "pief":
        raise r.fail("scenario.strategy", "a strategy that works on a normal-form game (nash, mixed-nash, dominance, pareto, "
                     "stackelberg): 'spe' needs the method 'pief'", strategy)

    # agents and actions
    raw_agents = r.array(doc["agents"], "agents")
    if not raw_agents:
        raise r.fail("agents", "at least one [[agents]] table", raw_agents)
    names: list[str] = []
    for k, raw in enumerate(raw_agents):
        t = r.table(raw, _join("agents", k))
        n = r.string(t.get("name"), _join(_join("agents", k), "name"))
        if n in names:
            raise r.fail(_join(_join("agents", k), "name"), "agent names to be unique", n)
        if n in SUBJECTS:
            raise r.fail(_join(_join("agents", k), "name"), f"an agent name other than {', '.join(SUBJECTS)} (they are rule words)", n)
        names.append(n)
    agents: list[Agent] = []
    progress: dict[tuple[str, str], float] = {}
    progress_cases: dict[tuple[str, str], tuple[Case, ...]] = {}
    units: dict[tuple[str, str], float] = {}
    for k, raw in enumerate(raw_agents):
        ak = _join("agents", k)
        t = r.table(raw, ak)
        r.keys(t, ak, AGENT_KEYS, AGENT_KEYS)
        kind = r.string(t["kind"], _join(ak, "kind"), ("human", "robot"))
        actions = []
        raw_actions = r.array(t["actions"], _join(ak, "actions"))
        if not raw_actions:
            raise r.fail(_join(ak, "actions"), "at least one action (Eq. 4: {A_i} is not empty)", raw_actions)
        seen: set[str] = set()
        for j, raw_action in enumerate(raw_actions):
            xk = _join(_join(ak, "actions"), j)
            a = r.table(raw_action, xk)
            r.keys(a, xk, ACTION_KEYS, ("name", "duration", "progress"))
            an = r.string(a["name"], _join(xk, "name"))
            if an in seen:
                raise r.fail(_join(xk, "name"), f"action names of agent {names[k]!r} to be unique", an)
            seen.add(an)
            duration = r.number(a["duration"], _join(xk, "duration"), 0.0)
            g = r.number(a["progress"], _join(xk, "progress"))
            key = (names[k], an)
            progress[key] = g
            cases = _cases(r, a.get("progress_cases", []), _join(xk, "progress_cases"), names, allow_g=False)
            progress_cases[key] = cases
            for c, case in enumerate(cases):
                if case.value != 0 and duration <= 0:
                    raise r.fail(_join(xk, "duration"), f"a duration > 0 s: progress case {c} gives G = {case.value:g} "
                                 "and Eq. 12 divides by the duration", duration)
            if g != 0 and duration <= 0:
                raise r.fail(_join(xk, "duration"), f"a duration > 0 s for an action with progress G = {g:g} "
                             "(Eq. 12 divides by it; only G = 0 actions may take 0 s)", duration)
            units[key] = r.number(a.get("units", 0), _join(xk, "units"), 0.0)
            desc = a.get("description", "")
            if not isinstance(desc, str):
                raise r.fail(_join(xk, "description"), "a string", _short(desc))
            actions.append(Action(an, duration, desc))
        agents.append(Agent(names[k], kind, tuple(actions)))  # type: ignore[arg-type]

    # behaviour (stochastic humans, Sec. 5.4.1)
    behaviour: dict[str, dict[str, float]] = {}
    raw_behaviour = r.table(doc.get("behaviour", {}), "behaviour")
    for agent_name, probs in raw_behaviour.items():
        bk = _join("behaviour", agent_name)
        if agent_name not in names:
            raise r.fail(bk, f"an agent name ({', '.join(names)})", agent_name)
        table = r.table(probs, bk)
        agent = agents[names.index(agent_name)]
        r.keys(table, bk, agent.action_names)
        values = {a: r.number(v, _join(bk, a), 0.0, 1.0) for a, v in table.items()}
        total = sum(values.values())
        if abs(total - 1.0) > 1e-9:
            raise r.fail(bk, "probabilities that sum to 1", f"sum {total:g} of {values}")
        behaviour[agent_name] = values

    # observed agents
    default_observe = [a.name for a in agents if a.kind == "human"] if order == "sequential" else []
    raw_observe = r.array(head.get("observe", default_observe), "scenario.observe")
    observe: list[str] = []
    for k, o in enumerate(raw_observe):
        ok = _join("scenario.observe", k)
        if o not in names:
            raise r.fail(ok, f"an agent name ({', '.join(names)})", _short(o))
        if o in observe:
            raise r.fail(ok, "each agent at most once", o)
        observe.append(o)
    if order == "sequential" and observe:
        positions = sorted(names.index(o) for o in observe)
        if positions != list(range(len(positions))):
            raise r.fail("scenario.observe", "the agents who act first (a sequential decision can only observe "
                         f"moves already made): a prefix of {names}", observe)

    # quantities
    raw_quantities = r.table(doc.get("quantities", {}), "quantities")
    specs: dict[str, QuantitySpec] = {}
    for qn, qv in raw_quantities.items():
        qk = _join("quantities", qn)
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", qn):
            raise r.fail(qk, "a quantity name made of letters, digits and _", qn)
        if isinstance(qv, dict):
            r.keys(qv, qk, ("expected_time_per_unit",), ("expected_time_per_unit",))
            specs[qn] = QuantitySpec(qn, time_per_unit_of=r.string(qv["expected_time_per_unit"], _join(qk, "expected_time_per_unit")))
        else:
            specs[qn] = QuantitySpec(qn, value=r.number(qv, qk))

    # metric sets
    raw_sets = r.table(doc["metric_sets"], "metric_sets")
    if not raw_sets:
        raise r.fail("metric_sets", "at least one metric set, e.g. [metric_sets.C1] with terms = []", raw_sets)
    metric_sets: dict[str, MetricSet] = {}
    needs: dict[str, tuple[str, ...]] = {}
    for set_name, raw_set in raw_sets.items():
        sk = _join("metric_sets", set_name)
        st = r.table(raw_set, sk)
        r.keys(st, sk, ("description", "terms"))
        sdesc = st.get("description", "")
        if not isinstance(sdesc, str):
            raise r.fail(_join(sk, "description"), "a string", _short(sdesc))
        terms = []
        wanted: list[str] = []
        for k, raw_term in enumerate(r.array(st.get("terms", []), _join(sk, "terms"))):
            tk = _join(_join(sk, "terms"), k)
            term = r.table(raw_term, tk)
            r.keys(term, tk, TERM_KEYS, ("metrics", "rule"))
            metric_names = term["metrics"]
            if isinstance(metric_names, str):
                metric_names = [metric_names]
            metric_names = r.array(metric_names, _join(tk, "metrics"))
            if not metric_names:
                raise r.fail(_join(tk, "metrics"), "at least one metric name", metric_names)
            for m, mn in enumerate(metric_names):
                r.string(mn, _join(_join(tk, "metrics"), m), tuple(sorted(CATALOGUE)))
            weight = r.number(term.get("weight", 1.0), _join(tk, "weight"), 0.0, 1.0)
            rule_value = term["rule"]
            rk = _join(tk, "rule")
            if isinstance(rule_value, str):
                r.string(rule_value, rk, tuple(sorted(REWARD_RULES)))
                params = r.table(term.get("parameters", {}), _join(tk, "parameters"))
                try:
                    rule = reward_rule(rule_value, **params)
                except HrcoptError as exc:
                    raise r.fail(_join(tk, "parameters"), f"parameters of rule {rule_value!r} ({exc})", params) from None
                wanted.extend(REWARD_RULES[rule_value].quantities)
            else:
                if "parameters" in term:
                    raise r.fail(_join(tk, "parameters"), "no parameters for a comparison-table rule", term["parameters"])
                rt = r.table(rule_value, rk)
                r.keys(rt, rk, ("default", "cases"), ("cases",))
                rule = ComparisonRule(
                    _cases(r, rt["cases"], _join(rk, "cases"), names, allow_g=True),
                    r.number(rt.get("default", 1.0), _join(rk, "default")),
                    units,
                )
                wanted.extend(rule.quantity_names)
            terms.append(WeightedReward(tuple(metric_names), rule, weight))
        for q in wanted:
            if q not in specs:
                raise r.fail(sk, f"the quantity {q!r} its rules read to be defined in [quantities]",
                             f"defined: {sorted(specs) or 'none'}")
        metric_sets[set_name] = MetricSet(set_name, tuple(terms), sdesc)
        needs[set_name] = tuple(dict.fromkeys(wanted))

    for qn, spec in specs.items():
        if spec.time_per_unit_of is not None:
            if spec.time_per_unit_of not in metric_sets:
                raise r.fail(_join(_join("quantities", qn), "expected_time_per_unit"),
                             f"the name of a metric set ({', '.join(metric_sets)})", spec.time_per_unit_of)
            if not observe:
                raise r.fail("scenario.observe", f"the agents whose actions quantity {qn!r} (Eq. 15) averages over", observe)
            missing = [o for o in observe if o not in behaviour]
            if missing:
                raise r.fail(_join("behaviour", missing[0]), f"the action probabilities of {missing[0]!r}: "
                             f"quantity {qn!r} (Eq. 15) weighs its actions by them", show=False)
    chosen = r.string(head["metrics"], "scenario.metrics", tuple(metric_sets))

    simulation = None
    if "simulation" in doc:
        sim = r.table(doc["simulation"], "simulation")
        r.keys(sim, "simulation", ("cubes", "games", "seed", "baseline"), ("cubes", "games", "baseline"))
        simulation = SimulationSpec(
            r.integer(sim["cubes"], "simulation.cubes", 1),
            r.integer(sim["games"], "simulation.games", 1),
            r.integer(sim.get("seed", 1), "simulation.seed", 0),
            r.string(sim["baseline"], "simulation.baseline", tuple(metric_sets)),
        )
        shape = [(a.kind, a.action_names) for a in agents]
        if shape != [("human", ("g", "w", "b")), ("robot", ("g", "w", "c"))] or order != "sequential":
            raise r.fail("simulation", "an assembly-task scenario (Sec. 5.4): agents a human with actions g, w, b then "
                         "a robot with g, w, c, in sequence", [f"{a.name}: {', '.join(a.action_names)}" for a in agents])
        if names[0] not in behaviour:
            raise r.fail(_join("behaviour", names[0]), f"the action probabilities of {names[0]!r} (the simulated human)", show=False)
        if tuple(observe) != (names[0],):
            raise r.fail("scenario.observe", f"[{names[0]!r}]: the robot reacts to the human's action", observe)
        if games_too_many(simulation.games):
            raise r.fail("simulation.games", "at most 10000000 games", simulation.games)

    constraint = TableConstraint(progress, {k: v for k, v in progress_cases.items() if v}, units)
    scenario = Scenario(source, name, description, tuple(agents), order, iteration_time, constraint, metric_sets, chosen,
                        method, strategy, behaviour, specs, tuple(observe), units, simulation, needs)
    # t(...) terms in progress cases read durations from an iteration of the same agents.
    object.__setattr__(constraint, "iteration_for_terms", Iteration(tuple(agents), constraint, iteration_time, order))  # type: ignore[arg-type]
    return scenario


def games_too_many(games: int) -> bool:
    return games > 10_000_000


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. A bare name (``assembly_c3``) is looked up among the
    scenarios shipped with hrcopt."""
    p = Path(path)
    if not p.exists() and not p.suffix and (SCENARIO_DIR / f"{p.name}.toml").exists():
        p = SCENARIO_DIR / f"{p.name}.toml"
    source = str(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        shipped = ", ".join(sorted(f.stem for f in SCENARIO_DIR.glob("*.toml")))
        raise ScenarioError(f"{source}: expected an existing scenario file (or a shipped one: {shipped})") from None
    except OSError as exc:
        raise ScenarioError(f"{source}: expected a readable file: {exc.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{source}: expected a UTF-8 text file (TOML)") from None
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(_one_line(f"{source}: expected valid TOML: {exc}")) from None
    return parse_scenario(document, source)


def shipped_scenarios() -> dict[str, Path]:
    """The scenario files shipped with hrcopt, by name."""
    return {f.stem: f for f in sorted(SCENARIO_DIR.glob("*.toml"))}


__all__ = ["Case", "ComparisonRule", "Condition", "Scenario", "TableConstraint", "Term", "load_scenario",
           "parse_scenario", "shipped_scenarios", "solution_document"]
