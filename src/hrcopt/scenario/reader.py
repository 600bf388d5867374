"""Reading and validating scenario files (TOML).

``load_scenario(path)`` reads a file, ``parse_scenario(document, source)`` an already-parsed
TOML document; both return a :class:`~hrcopt.scenario.model.Scenario`. Every mistake is a
:class:`~hrcopt.errors.ScenarioError` whose message names the file, the key (its dotted path,
``agents[1].actions[0].progress_cases[0].when[0].op``) and what was expected; nothing of the
file is ever evaluated as code.

Beyond the shape of each value the reader refuses what would give a silent wrong answer: a
condition that compares with an action no agent it can mean has, a term on an agent that
never precedes (``a(previous)`` in a case of the first agent), a flag that is not declared, a
quantity nobody defines, quantities that depend on themselves (metric sets are built in
dependency order), and, through the iteration checker (:mod:`hrcopt.core.checker`), a task
progress G outside {-1, 0, 1} or a utility that is not a finite number, in every state of a
multi-turn task.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrcopt.core import Action, Agent, MetricSet, WeightedReward
from hrcopt.core.decision import TIE_RULES, TieBreak
from hrcopt.core.utility import Quantity
from hrcopt.errors import HrcoptError, ScenarioError
from hrcopt.files import read_text
from hrcopt.metrics import CATALOGUE, METRIC_ALIASES, REWARD_RULES, FixedQuantity, Metric, TimePerUnit, reward_rule
from hrcopt.scenario.model import EVERY_UNIT_DONE, GridSpec, Scenario, SimulationSpec, TaskSpec, one_line
from hrcopt.scenario.rules import (
    MEASURED,
    OPERATORS,
    OVER_ITERATIONS,
    SUBJECTS,
    ActionEffect,
    Case,
    ComparisonRule,
    Condition,
    Effect,
    MoveMeasure,
    StateTest,
    TableConstraint,
    Term,
)

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "data" / "scenarios"

TOP_KEYS = ("scenario", "agents", "metrics", "metric_sets", "quantities", "behaviour", "task", "simulation", "grid")
SCENARIO_KEYS = ("name", "description", "order", "iteration_time", "method", "strategy", "metrics", "observe", "tie_break",
                 "tie_seed")
AGENT_KEYS = ("name", "kind", "actions")
ACTION_KEYS = ("name", "duration", "progress", "progress_cases", "units", "description")
TERM_KEYS = ("metrics", "weight", "rule", "parameters")
TASK_KEYS = ("units", "flags", "complete", "effects", "legal")
EFFECT_KEYS = ("done", "set", "clear", "cases")
SIMULATION_KEYS = ("games", "seed", "baseline")
GRID_KEYS = ("human", "step", "points", "units", "durations", "scales", "metrics", "optimal")
METRIC_KEYS = ("label", "description", "unit", "of", "agents", "cases", "over_iterations", "better")
MAX_GAMES = 10_000_000
MAX_FLAGS = 12
PROGRESS = (-1.0, 0.0, 1.0)

_AGENT_TERM = re.compile(r"^\s*(G|t|a|units)\(\s*([A-Za-z_][A-Za-z0-9_\-]*)\s*\)\s*$")
_NAMED_TERM = re.compile(r"^\s*(quantity|flag)\(\s*([A-Za-z_][A-Za-z0-9_]*)\s*\)\s*$")
_STATE_WORD = re.compile(r"^\s*(done|remaining)\s*$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_\-]+$")
TERM_HELP = ("a number, an action name, or a term G(x), t(x), a(x), units(x), quantity(NAME), done, remaining, "
             "flag(NAME)")


# ---------------------------------------------------------------------------------------------
# Typed access to the document


def _short(value: Any) -> Any:
    text = repr(value)
    return value if len(text) <= 60 else text[:57] + "..."


def join(key: str, sub: str | int) -> str:
    """The dotted path of a key, as TOML writes it (a key that is not bare is quoted)."""
    if isinstance(sub, int):
        return f"{key}[{sub}]"
    part = sub if _BARE_KEY.match(sub) else repr(sub)
    return f"{key}.{part}" if key else part


class Reader:
    """Typed access to the document; every failure names the file, the key and what was expected."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, expected: str, got: Any = None, *, show: bool = True) -> ScenarioError:
        got_text = f", got {got!r}" if show else ""
        return ScenarioError(one_line(f"{self.source}: {key or '(top level)'}: expected {expected}{got_text}"))

    def table(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, "a table", _short(value))
        return value

    def keys(self, table: Mapping[str, Any], key: str, allowed: Sequence[str], required: Sequence[str] = ()) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(join(key, k), f"one of the keys {', '.join(allowed)} (unknown key)", k)
        for k in required:
            if k not in table:
                raise self.fail(join(key, k), "this key to be present (it is required)", show=False)

    def string(self, value: Any, key: str, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, "a non-empty string" + (f" (one of {', '.join(choices)})" if choices else ""), _short(value))
        if choices is not None and value not in choices:
            raise self.fail(key, f"one of {', '.join(choices)}", value)
        return value

    def text(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.fail(key, "a string", _short(value))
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

    def progress(self, value: Any, key: str) -> float:
        g = self.number(value, key)
        if g not in PROGRESS:
            raise self.fail(key, "a task progress G of -1, 0 or 1 (Table 2)", value)
        return g

    def array(self, value: Any, key: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(key, "an array", _short(value))
        return value

    def integer(self, value: Any, key: str, low: int, high: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
            span = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
            raise self.fail(key, span, _short(value))
        return value

    def names(self, value: Any, key: str, what: str) -> list[str]:
        out: list[str] = []
        for k, item in enumerate(self.array(value, key)):
            if not isinstance(item, str) or not _NAME.match(item):
                raise self.fail(join(key, k), f"{what} made of letters, digits and _", _short(item))
            if item in out:
                raise self.fail(join(key, k), f"each {what} once", item)
            out.append(item)
        return out


# ---------------------------------------------------------------------------------------------
# Conditions: where a condition stands decides which terms it may use and which agents
# ``self``, ``previous``... can be.


@dataclass(frozen=True)
class Place:
    """Where conditions are read: ``agent`` (index) for a progress case of that agent's
    action, None for a reward rule (any agent) or a [task] rule (no agent: state terms only)."""

    agents: tuple[Agent, ...]
    flags: tuple[str, ...]
    kind: str  # "progress", "rule", "measure" (a declared metric: the moves of an iteration) or "state"
    agent: int | None = None
    multi_turn: bool = False  # state terms are allowed (a [task] table)

    def candidates(self, subject: str) -> list[int]:
        """The agents a subject can stand for here."""
        n = len(self.agents)
        names = [a.name for a in self.agents]
        if subject in names:
            return [names.index(subject)]
        k = self.agent
        if subject == "self":
            return [k] if k is not None else list(range(n))
        if subject == "other":
            return [j for j in range(n) if j != k] if k is not None else list(range(n))
        if subject == "previous":
            return [k - 1] if k is not None and k > 0 else ([] if k is not None else list(range(n - 1)))
        return [k + 1] if k is not None and k + 1 < n else ([] if k is not None else list(range(1, n)))


def read_term(r: Reader, value: Any, key: str, place: Place) -> Term:
    if isinstance(value, bool):
        raise r.fail(key, TERM_HELP, value)
    if isinstance(value, (int, float)):
        return Term("number", value=r.number(value, key))
    if not isinstance(value, str) or not value.strip():
        raise r.fail(key, TERM_HELP, _short(value))
    names = [a.name for a in place.agents]
    m = _AGENT_TERM.match(value)
    if m:
        kind, subject = m.groups()
        if place.kind == "state":
            raise r.fail(key, "a condition on the task's state: done, remaining, flag(NAME) or numbers (a [task] rule "
                         "reads the state, not the actions of an iteration)", value)
        if subject not in SUBJECTS and subject not in names:
            raise r.fail(key, f"a term whose agent is one of {', '.join(SUBJECTS + tuple(names))}", value)
        if kind == "G" and place.kind not in ("rule", "measure"):
            raise r.fail(key, "no G(...) term in a progress case (G is what the case defines); use a(x) or t(x)", value)
        if not place.candidates(subject):
            who = place.agents[place.agent].name if place.agent is not None else "any agent"
            raise r.fail(key, f"a term on an agent that acts in the iteration: there is no {subject!r} agent for "
                         f"{who!r}", value)
        return Term(kind, subject)
    m = _NAMED_TERM.match(value)
    if m:
        kind, name = m.groups()
        if kind == "quantity":
            if place.kind != "rule":
                raise r.fail(key, "quantity(NAME) only in a reward rule (a metric set's quantities are computed for its "
                             "robot; a metric reads the moves played)", value)
            return Term("quantity", name)
        return _state_term(r, Term("flag", name), key, place, value)
    m = _STATE_WORD.match(value)
    if m:
        return _state_term(r, Term(m.group(1)), key, place, value)
    if "(" in value or ")" in value:
        raise r.fail(key, TERM_HELP + " (x: self, other, previous, next or an agent)", value)
    if place.kind == "state":
        raise r.fail(key, "a condition on the task's state: done, remaining, flag(NAME) or numbers", value)
    return Term("literal", value=value)


def _state_term(r: Reader, term: Term, key: str, place: Place, text: str) -> Term:
    if place.kind == "measure":
        raise r.fail(key, "no state term in a metric (it measures the moves of an iteration: a(x), t(x), G(x), units(x))",
                     text)
    if place.kind == "rule":
        raise r.fail(key, "no state term in a reward rule (a robot's iteration is the same in every state); a "
                     "progress case or a [task] rule may read the state", text)
    if not place.multi_turn:
        raise r.fail(key, "a state term only in a multi-turn task (a [task] table)", text)
    if term.kind == "flag" and term.subject not in place.flags:
        raise r.fail(key, f"a flag declared in task.flags ({', '.join(place.flags) or 'none'})", text)
    return term


def read_condition(r: Reader, value: Any, key: str, place: Place) -> Condition:
    table = r.table(value, key)
    r.keys(table, key, ("left", "op", "right"), ("left", "op", "right"))
    op = r.string(table["op"], join(key, "op"), OPERATORS)
    left = read_term(r, table["left"], join(key, "left"), place)
    right = read_term(r, table["right"], join(key, "right"), place)
    shown = f"{table['left']!r} {op} {table['right']!r}"
    if left.is_numeric != right.is_numeric:
        raise r.fail(key, "both sides numbers (G, t, units, quantity, done, remaining, flag, numbers) or both action "
                     "names (a(x), names)", shown)
    if left.kind == right.kind and left.kind in ("literal", "number"):
        raise r.fail(key, "at least one side to be a term such as a(previous)", shown)
    if not left.is_numeric and op not in ("==", "!="):
        raise r.fail(join(key, "op"), "== or != when comparing action names", op)
    for side, term, other in (("right", right, left), ("left", left, right)):
        if term.kind == "literal" and other.kind == "a":
            agents = [place.agents[k] for k in place.candidates(other.subject)]
            known = sorted({x for a in agents for x in a.action_names})
            if term.value not in known:
                who = ", ".join(repr(a.name) for a in agents)
                raise r.fail(join(key, side), f"an action of {who} ({', '.join(known)}): {other} names no other", term.value)
    return Condition(left, op, right)


def read_conditions(r: Reader, value: Any, key: str, place: Place) -> tuple[Condition, ...]:
    return tuple(read_condition(r, c, join(key, j), place) for j, c in enumerate(r.array(value, key)))


def read_cases(r: Reader, value: Any, key: str, place: Place, read_value) -> tuple[Case, ...]:  # noqa: ANN001
    out = []
    for k, item in enumerate(r.array(value, key)):
        ck = join(key, k)
        table = r.table(item, ck)
        out.append(Case(read_value(table, ck), read_conditions(r, table.get("when", []), join(ck, "when"), place)))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# The document


def parse_scenario(document: Any, source: str = "<scenario>") -> Scenario:
    """Validate a parsed TOML document and build the :class:`~hrcopt.scenario.model.Scenario`."""
    try:
        return _parse(document, source)
    except ScenarioError:
        raise
    except HrcoptError as exc:  # a check of the core types: still name the file
        raise ScenarioError(one_line(f"{source}: agents: expected a valid task ({exc})")) from None


def _grid(r: Reader, raw: Any, agents: Sequence[Agent], metric_sets: Sequence[str], task_spec: TaskSpec | None) -> GridSpec:
    """The ``[grid]`` table (:class:`~hrcopt.scenario.model.GridSpec`), every key checked."""
    grid = r.table(raw, "grid")
    r.keys(grid, "grid", GRID_KEYS)
    if task_spec is None:
        raise r.fail("grid", "a [task] table: the grid study plays the task over iterations", show=False)
    humans = [a for a in agents if a.kind == "human"]
    if not humans:
        raise r.fail("grid", "a human agent whose behaviour the grid sweeps", show=False)
    human = next(a for a in humans if a.name == r.string(grid.get("human", humans[0].name), "grid.human",
                                                        tuple(a.name for a in humans)))
    step = r.number(grid.get("step", 0.1), "grid.step", 0.0, 1.0, strict_low=True)
    if abs(1.0 / step - round(1.0 / step)) > 1e-9:
        raise r.fail("grid.step", "a step that divides 1 (0.1, 0.25, 0.5, ...)", step)
    points = None
    if "points" in grid:
        points = []
        for k, raw_point in enumerate(r.array(grid["points"], "grid.points")):
            key = join("grid.points", k)
            point = r.table(raw_point, key)
            for action in point:
                r.string(action, join(key, action), human.action_names)
            values = {a: r.number(point.get(a, 0.0), join(key, a), 0.0, 1.0) for a in human.action_names}
            if abs(sum(values.values()) - 1.0) > 1e-9:
                raise r.fail(key, f"probabilities of {human.name!r}'s actions that sum to 1", point)
            points.append(values)
        if not points:
            raise r.fail("grid.points", "at least one point (action -> probability)", [])
    units = None
    if "units" in grid:
        units = tuple(r.integer(u, join("grid.units", k), 1) for k, u in enumerate(r.array(grid["units"], "grid.units")))
        if not units:
            raise r.fail("grid.units", "at least one number of units", [])
    durations = None
    if "durations" in grid:
        durations = {}
        for agent_name, actions in r.table(grid["durations"], "grid.durations").items():
            agent = next((a for a in agents if a.name == agent_name), None)
            if agent is None:
                raise r.fail(join("grid.durations", agent_name), f"an agent of the file ({', '.join(a.name for a in agents)})",
                             agent_name)
            key = join("grid.durations", agent_name)
            durations[agent_name] = {r.string(a, join(key, a), agent.action_names): r.number(t, join(key, a), 0.0)
                                     for a, t in r.table(actions, key).items()}
    scales = (1.0,)
    if "scales" in grid:
        scales = tuple(r.number(x, join("grid.scales", k), 0.0, strict_low=True)
                       for k, x in enumerate(r.array(grid["scales"], "grid.scales")))
        if not scales:
            raise r.fail("grid.scales", "at least one scale of the robots' durations", [])
    metrics = None
    if "metrics" in grid:
        metrics = tuple(r.string(m, join("grid.metrics", k), tuple(metric_sets))
                        for k, m in enumerate(r.array(grid["metrics"], "grid.metrics")))
        if not metrics or len(set(metrics)) != len(metrics):
            raise r.fail("grid.metrics", "metric sets of the file, each once (the last is the baseline)", list(metrics))
    optimal = grid.get("optimal", True)
    if not isinstance(optimal, bool):
        raise r.fail("grid.optimal", "true or false", optimal)
    return GridSpec(human.name, step, None if points is None else tuple(points), units, durations, scales, metrics, optimal)


def _parse(document: Any, source: str) -> Scenario:
    import copy

    from hrcopt.methods import METHODS
    from hrcopt.strategies import STRATEGIES

    r = Reader(source)
    doc = r.table(document, "")
    if "extends" in doc:
        raise r.fail("extends", "a file read by load_scenario (extends names a file relative to the file that says it; "
                     "a document given as data has no folder)", doc["extends"])
    r.keys(doc, "", TOP_KEYS, ("scenario", "agents", "metric_sets"))
    head = r.table(doc["scenario"], "scenario")
    r.keys(head, "scenario", SCENARIO_KEYS, ("name", "iteration_time", "method", "strategy", "metrics"))
    name = r.string(head["name"], "scenario.name")
    description = r.text(head.get("description", ""), "scenario.description")
    order = r.string(head.get("order", "sequential"), "scenario.order", ("sequential", "simultaneous"))
    iteration_time = r.number(head["iteration_time"], "scenario.iteration_time", 0.0, strict_low=True)
    method = r.string(head["method"], "scenario.method", tuple(sorted(METHODS)))
    strategy = r.string(head["strategy"], "scenario.strategy", tuple(sorted(STRATEGIES)))
    if method == "pief" and order != "sequential":
        raise r.fail("scenario.method", "a method for simultaneous moves ('normal-form'): PIEF needs agents acting in sequence", method)
    if strategy == "spe" and method != "pief":
        raise r.fail("scenario.strategy", "a strategy that works on a normal-form game (nash, mixed-nash, dominance, pareto, "
                     "stackelberg): 'spe' needs the method 'pief'", strategy)

    agents, raw_agents = _agents(r, doc)
    raw_task = doc.get("task")
    flags = tuple(r.names(r.table(raw_task, "task").get("flags", []), "task.flags", "a flag name")) if raw_task is not None else ()
    if len(flags) > MAX_FLAGS:
        raise r.fail("task.flags", f"at most {MAX_FLAGS} flags", flags)
    if "done" in flags:  # a state is written {"done": units done, <flag>: true/false, ...}
        raise r.fail(join("task.flags", flags.index("done")), "a flag name other than done (the state's units done)", "done")
    constraint = _constraint(r, agents, raw_agents, flags, multi_turn=raw_task is not None)
    task_spec = _task(r, raw_task, agents, flags) if raw_task is not None else None
    behaviour = _behaviour(r, doc, agents)
    observe = _observe(r, head, agents, order)
    tie_break = _tie_break(r, head, agents)
    specs = _quantity_specs(r, doc)
    declared = _declared_metrics(r, doc, agents)
    metric_sets = _metric_sets(r, doc, agents, flags, specs, tuple(declared))
    _check_time_per_unit(r, specs, metric_sets, agents, behaviour, order)
    chosen = r.string(head["metrics"], "scenario.metrics", tuple(metric_sets))

    simulation = None
    if "simulation" in doc:
        sim = r.table(doc["simulation"], "simulation")
        r.keys(sim, "simulation", SIMULATION_KEYS, ("games", "baseline"))
        simulation = SimulationSpec(
            r.integer(sim["games"], "simulation.games", 1, MAX_GAMES),
            r.integer(sim.get("seed", 1), "simulation.seed", 0),
            r.string(sim["baseline"], "simulation.baseline", tuple(metric_sets)),
        )
        if task_spec is None:
            raise r.fail("simulation", "a [task] table: the simulation plays the task over iterations", show=False)
        missing = [a.name for a in agents if a.kind == "human" and a.name not in behaviour]
        if missing:
            raise r.fail(join("behaviour", missing[0]), f"the action probabilities of {missing[0]!r} (the simulated human)",
                         show=False)

    grid = _grid(r, doc["grid"], agents, tuple(metric_sets), task_spec) if "grid" in doc else None
    scenario = Scenario(source, name, description, tuple(agents), order, iteration_time, constraint,  # type: ignore[arg-type]
                        metric_sets, chosen, method, strategy, behaviour, tuple(observe), task_spec, simulation,
                        copy.deepcopy(doc), parse_scenario, tie_break=tie_break, declared_metrics=declared, grid=grid)
    if task_spec is not None:
        _check_task(r, scenario)
    _check(r, scenario)
    return scenario


def _agents(r: Reader, doc: Mapping[str, Any]) -> tuple[list[Agent], list[dict[str, Any]]]:
    raw_agents = r.array(doc["agents"], "agents")
    if not raw_agents:
        raise r.fail("agents", "at least one [[agents]] table", raw_agents)
    names: list[str] = []
    tables = []
    for k, raw in enumerate(raw_agents):
        ak = join("agents", k)
        t = r.table(raw, ak)
        n = r.string(t.get("name"), join(ak, "name"))
        if n in names:
            raise r.fail(join(ak, "name"), "agent names to be unique", n)
        if n in SUBJECTS:
            raise r.fail(join(ak, "name"), f"an agent name other than {', '.join(SUBJECTS)} (they are rule words)", n)
        names.append(n)
        tables.append(t)
    agents: list[Agent] = []
    for k, t in enumerate(tables):
        ak = join("agents", k)
        r.keys(t, ak, AGENT_KEYS, AGENT_KEYS)
        kind = r.string(t["kind"], join(ak, "kind"), ("human", "robot"))
        raw_actions = r.array(t["actions"], join(ak, "actions"))
        if not raw_actions:
            raise r.fail(join(ak, "actions"), "at least one action (Eq. 4: {A_i} is not empty)", raw_actions)
        actions = []
        seen: set[str] = set()
        for j, raw_action in enumerate(raw_actions):
            xk = join(join(ak, "actions"), j)
            a = r.table(raw_action, xk)
            r.keys(a, xk, ACTION_KEYS, ("name", "duration", "progress"))
            an = r.string(a["name"], join(xk, "name"))
            if an in seen:
                raise r.fail(join(xk, "name"), f"action names of agent {names[k]!r} to be unique", an)
            seen.add(an)
            duration = r.number(a["duration"], join(xk, "duration"), 0.0)
            units = r.number(a.get("units", 0), join(xk, "units"), 0.0)
            actions.append(Action(an, duration, r.text(a.get("description", ""), join(xk, "description")), units))
        agents.append(Agent(names[k], kind, tuple(actions)))  # type: ignore[arg-type]
    return agents, tables


def _constraint(r: Reader, agents: list[Agent], tables: list[dict[str, Any]], flags: tuple[str, ...],
                multi_turn: bool) -> TableConstraint:
    """{G} of Table 2: every action's progress and its progress cases."""
    progress: dict[tuple[str, str], float] = {}
    cases: dict[tuple[str, str], tuple[Case, ...]] = {}
    for k, (agent, t) in enumerate(zip(agents, tables)):
        place = Place(tuple(agents), flags, "progress", k, multi_turn)
        for j, raw in enumerate(t["actions"]):
            xk = join(join(join("agents", k), "actions"), j)
            action = agent.actions[j]
            key = (agent.name, action.name)
            g = r.progress(raw["progress"], join(xk, "progress"))
            progress[key] = g
            found = read_cases(r, raw.get("progress_cases", []), join(xk, "progress_cases"), place,
                               lambda table, ck: _case_value(r, table, ck))
            if found:
                cases[key] = found
            for c, case in enumerate(found):
                if case.value != 0 and action.duration <= 0:
                    raise r.fail(join(xk, "duration"), f"a duration > 0 s: progress case {c} gives G = {case.value:g} "
                                 "and Eq. 12 divides by the duration", action.duration)
            if g != 0 and action.duration <= 0:
                raise r.fail(join(xk, "duration"), f"a duration > 0 s for an action with progress G = {g:g} "
                             "(Eq. 12 divides by it; only G = 0 actions may take 0 s)", action.duration)
    return TableConstraint(tuple(agents), progress, cases)


def _case_value(r: Reader, table: Mapping[str, Any], key: str) -> float:
    r.keys(table, key, ("value", "when"), ("value",))
    return r.progress(table["value"], join(key, "value"))


def _task(r: Reader, raw: Any, agents: list[Agent], flags: tuple[str, ...]) -> TaskSpec:
    """The ``[task]`` table: units, flags, effects, legality, completion."""
    t = r.table(raw, "task")
    r.keys(t, "task", TASK_KEYS, ("units",))
    units = r.integer(t["units"], "task.units", 1, 1_000_000)
    place = Place(tuple(agents), flags, "state", None, True)
    by_name = {a.name: a for a in agents}

    def agent_actions(table_key: str) -> list[tuple[str, str, Any, str]]:
        out = []
        for agent_name, actions in r.table(t.get(table_key, {}), join("task", table_key)).items():
            ak = join(join("task", table_key), agent_name)
            if agent_name not in by_name:
                raise r.fail(ak, f"an agent name ({', '.join(by_name)})", agent_name)
            for action_name, value in r.table(actions, ak).items():
                xk = join(ak, action_name)
                if action_name not in by_name[agent_name].action_names:
                    raise r.fail(xk, f"an action of {agent_name!r} ({', '.join(by_name[agent_name].action_names)})",
                                 action_name)
                out.append((agent_name, action_name, value, xk))
        return out

    def effect(table: Mapping[str, Any], key: str, allowed: Sequence[str]) -> Effect:
        r.keys(table, key, allowed)
        done = r.integer(table.get("done", 0), join(key, "done"), -units, units) if "done" in table else 0
        sets = r.names(table.get("set", []), join(key, "set"), "a flag name")
        clears = r.names(table.get("clear", []), join(key, "clear"), "a flag name")
        for what, found in (("set", sets), ("clear", clears)):
            for k, f in enumerate(found):
                if f not in flags:
                    raise r.fail(join(join(key, what), k), f"a flag declared in task.flags ({', '.join(flags) or 'none'})", f)
        both = set(sets) & set(clears)
        if both:
            raise r.fail(key, "a flag either set or cleared, not both", sorted(both))
        return Effect(done, frozenset(sets), frozenset(clears))

    effects: dict[tuple[str, str], ActionEffect] = {}
    for agent_name, action_name, value, xk in agent_actions("effects"):
        table = r.table(value, xk)
        default = effect(table, xk, EFFECT_KEYS)
        cases = []
        for k, item in enumerate(r.array(table.get("cases", []), join(xk, "cases"))):
            ck = join(join(xk, "cases"), k)
            case = r.table(item, ck)
            when = read_conditions(r, case.get("when", []), join(ck, "when"), place)
            cases.append(Case(effect(case, ck, ("when", "done", "set", "clear")), when))
        effects[(agent_name, action_name)] = ActionEffect(default, tuple(cases))
    legal = {(agent_name, action_name): StateTest(read_conditions(r, value, xk, place))
             for agent_name, action_name, value, xk in agent_actions("legal")}
    complete = StateTest(read_conditions(r, t["complete"], "task.complete", place)) if "complete" in t else EVERY_UNIT_DONE
    if not any(e.done > 0 for ae in effects.values() for e in (ae.default, *(c.value for c in ae.cases))):
        raise r.fail("task.effects", "an action whose effect makes units done (done = 1, say): without one the task can "
                     "never be complete", show=False)
    return TaskSpec(units, flags, effects, legal, complete)


def _behaviour(r: Reader, doc: Mapping[str, Any], agents: list[Agent]) -> dict[str, dict[str, float]]:
    """The stochastic humans of Sec. 5.4.1: each a probability per action."""
    behaviour: dict[str, dict[str, float]] = {}
    by_name = {a.name: a for a in agents}
    for agent_name, probs in r.table(doc.get("behaviour", {}), "behaviour").items():
        bk = join("behaviour", agent_name)
        if agent_name not in by_name:
            raise r.fail(bk, f"an agent name ({', '.join(by_name)})", agent_name)
        agent = by_name[agent_name]
        if agent.kind != "human":
            raise r.fail(bk, "a human agent (the robot decides by d_{M,S}; a behaviour model is for humans)", agent_name)
        if isinstance(probs, str):  # a human-model file (hrcopt study fit's model.json): its population's mean
            from hrcopt.humans.population import behaviour_probabilities

            try:
                behaviour[agent_name] = behaviour_probabilities(probs, agent.action_names, Path(r.source).parent)
            except HrcoptError as exc:
                raise r.fail(bk, f"a readable human-model file ({exc})", show=False) from None
            continue
        table = r.table(probs, bk)
        r.keys(table, bk, agent.action_names)
        values = {a: r.number(v, join(bk, a), 0.0, 1.0) for a, v in table.items()}
        total = sum(values.values())
        if abs(total - 1.0) > 1e-9:
            raise r.fail(bk, "probabilities that sum to 1", f"sum {total:g} of {values}")
        behaviour[agent_name] = values
    return behaviour


def _observe(r: Reader, head: Mapping[str, Any], agents: list[Agent], order: str) -> list[str]:
    names = [a.name for a in agents]
    default = [a.name for a in agents if a.kind == "human"] if order == "sequential" else []
    observe: list[str] = []
    for k, o in enumerate(r.array(head.get("observe", default), "scenario.observe")):
        ok = join("scenario.observe", k)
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
    return observe


@dataclass(frozen=True)
class QuantitySpec:
    """A named quantity of the file: a number, or Eq. 15's expected time per task unit of a
    metric set."""

    name: str
    value: float | None = None
    time_per_unit_of: str | None = None


def _quantity_specs(r: Reader, doc: Mapping[str, Any]) -> dict[str, QuantitySpec]:
    specs: dict[str, QuantitySpec] = {}
    for qn, qv in r.table(doc.get("quantities", {}), "quantities").items():
        qk = join("quantities", qn)
        if not _NAME.match(qn):
            raise r.fail(qk, "a quantity name made of letters, digits and _", qn)
        if isinstance(qv, dict):
            r.keys(qv, qk, ("expected_time_per_unit",), ("expected_time_per_unit",))
            specs[qn] = QuantitySpec(qn, time_per_unit_of=r.string(qv["expected_time_per_unit"], join(qk, "expected_time_per_unit")))
        else:
            specs[qn] = QuantitySpec(qn, value=r.number(qv, qk))
    return specs


@dataclass(frozen=True)
class _TermSpec:
    metrics: tuple[str, ...]
    weight: float
    rule: str | tuple[tuple[Case, ...], float]  # a catalogue rule's name, or (cases, default)
    parameters: Mapping[str, Any]
    key: str
    reads: tuple[str, ...]


def _declared_metrics(r: Reader, doc: Mapping[str, Any], agents: list[Agent]) -> dict[str, Metric]:
    """The metrics {M} the file declares (``[metrics.NAME]``), each a :class:`MoveMeasure` of
    the moves of an iteration with its unit and how it makes a game's value (``over_iterations``:
    ``"sum"``, the metric adds up over iterations and can be a planning robot's objective, or
    ``"max"``)."""
    out: dict[str, Metric] = {}
    names = [a.name for a in agents]
    place = Place(tuple(agents), (), "measure")
    for metric_name, raw in r.table(doc.get("metrics", {}), "metrics").items():
        mk = join("metrics", metric_name)
        if not _NAME.match(metric_name):
            raise r.fail(mk, "a metric name made of letters, digits and _", metric_name)
        if metric_name in CATALOGUE or metric_name in METRIC_ALIASES:
            raise r.fail(mk, "a name the metric catalogue does not have (a file declares its own metrics; the catalogue's "
                         "are named as they are, see hrcopt metrics)", metric_name)
        t = r.table(raw, mk)
        r.keys(t, mk, METRIC_KEYS, ("unit", "of"))
        of = r.string(t["of"], join(mk, "of"), MEASURED)
        over = r.string(t.get("over_iterations", "sum"), join(mk, "over_iterations"), OVER_ITERATIONS)
        counted = r.names(t.get("agents", names), join(mk, "agents"), "an agent name")
        for k, agent in enumerate(counted):
            if agent not in names:
                raise r.fail(join(join(mk, "agents"), k), f"an agent name ({', '.join(names)})", agent)
        if not counted:
            raise r.fail(join(mk, "agents"), "at least one agent whose moves are measured", counted)

        def value(table: Mapping[str, Any], ck: str) -> bool:
            r.keys(table, ck, ("when",), ("when",))
            return True

        cases = read_cases(r, t.get("cases", []), join(mk, "cases"), place, value)
        description = r.text(t.get("description", ""), join(mk, "description"))
        why = "" if over == "sum" else (f"declared with over_iterations = \"max\" in {r.source}: a game's value is its "
                                         "largest iteration's")
        out[metric_name] = Metric(metric_name, r.text(t.get("label", metric_name), join(mk, "label")), (),
                                  description or f"the {of} of the moves of {', '.join(counted)} its cases select",
                                  MoveMeasure(tuple(agents), tuple(counted), cases, of, over),
                                  r.string(t.get("better", "lower"), join(mk, "better"), ("lower", "higher")),  # type: ignore[arg-type]
                                  r.text(t["unit"], join(mk, "unit")), over == "sum", why, over == "max")
    return out


def _metric_sets(r: Reader, doc: Mapping[str, Any], agents: list[Agent], flags: tuple[str, ...],
                 specs: Mapping[str, QuantitySpec], declared: tuple[str, ...] = ()) -> dict[str, MetricSet]:
    """The metric sets ({M}, {R}, {eps}) with their rules' quantities as Quantity objects
    (Eq. 15's TimePerUnit of another metric set, FixedQuantity), built in dependency order."""
    raw_sets = r.table(doc["metric_sets"], "metric_sets")
    if not raw_sets:
        raise r.fail("metric_sets", "at least one metric set, e.g. [metric_sets.C1] with terms = []", raw_sets)
    place = Place(tuple(agents), flags, "rule")
    parsed: dict[str, tuple[str, list[_TermSpec]]] = {}
    for set_name, raw_set in raw_sets.items():
        sk = join("metric_sets", set_name)
        st = r.table(raw_set, sk)
        r.keys(st, sk, ("description", "terms"))
        terms = []
        for k, raw_term in enumerate(r.array(st.get("terms", []), join(sk, "terms"))):
            terms.append(_term_spec(r, raw_term, join(join(sk, "terms"), k), place, declared))
        for term in terms:
            for q in term.reads:
                if q not in specs:
                    raise r.fail(sk, f"the quantity {q!r} its rules read to be defined in [quantities]",
                                 f"defined: {sorted(specs) or 'none'}")
        parsed[set_name] = (r.text(st.get("description", ""), join(sk, "description")), terms)
    for qn, spec in specs.items():
        if spec.time_per_unit_of is not None and spec.time_per_unit_of not in parsed:
            raise r.fail(join(join("quantities", qn), "expected_time_per_unit"),
                         f"the name of a metric set ({', '.join(parsed)})", spec.time_per_unit_of)

    built: dict[str, MetricSet] = {}
    quantities: dict[str, Quantity] = {}

    def build(set_name: str, path: tuple[str, ...]) -> MetricSet:
        if set_name in built:
            return built[set_name]
        description, terms = parsed[set_name]
        for term in terms:
            for q in term.reads:
                quantity(q, path + (set_name,))
        rewards = tuple(WeightedReward(t.metrics, _rule(r, t, quantities), t.weight) for t in terms)
        built[set_name] = MetricSet(set_name, rewards, description)
        return built[set_name]

    def quantity(q: str, path: tuple[str, ...]) -> Quantity:
        if q in quantities:
            return quantities[q]
        spec = specs[q]
        if spec.value is not None:
            quantities[q] = FixedQuantity(q, spec.value)
            return quantities[q]
        target = spec.time_per_unit_of
        assert target is not None
        if target in path:
            cycle = " -> ".join([*path[path.index(target):], f"{q} (expected time per unit under {target})", target])
            raise r.fail(join("quantities", q), "quantities that do not depend on themselves (a metric set cannot read "
                         f"Eq. 15 of itself); cycle {cycle}", show=False)
        quantities[q] = TimePerUnit(q, build(target, path))
        return quantities[q]

    for set_name in parsed:
        build(set_name, ())
    for q in specs:  # defined but read by no rule: still built (and checked)
        quantity(q, ())
    return {n: built[n] for n in parsed}


def _term_spec(r: Reader, raw_term: Any, tk: str, place: Place, declared: tuple[str, ...] = ()) -> _TermSpec:
    term = r.table(raw_term, tk)
    r.keys(term, tk, TERM_KEYS, ("metrics", "rule"))
    metric_names = term["metrics"]
    if isinstance(metric_names, str):
        metric_names = [metric_names]
    metric_names = r.array(metric_names, join(tk, "metrics"))
    if not metric_names:
        raise r.fail(join(tk, "metrics"), "at least one metric name", metric_names)
    for m, mn in enumerate(metric_names):
        r.string(mn, join(join(tk, "metrics"), m), (*declared, *sorted(CATALOGUE)))
    weight = r.number(term.get("weight", 1.0), join(tk, "weight"), 0.0, 1.0)
    rule_value = term["rule"]
    rk = join(tk, "rule")
    if isinstance(rule_value, str):
        r.string(rule_value, rk, tuple(sorted(REWARD_RULES)))
        params = r.table(term.get("parameters", {}), join(tk, "parameters"))
        return _TermSpec(tuple(metric_names), weight, rule_value, params, tk, tuple(REWARD_RULES[rule_value].quantities))
    if "parameters" in term:
        raise r.fail(join(tk, "parameters"), "no parameters for a comparison-table rule", term["parameters"])
    rt = r.table(rule_value, rk)
    r.keys(rt, rk, ("default", "cases"), ("cases",))

    def value(table: Mapping[str, Any], ck: str) -> float:
        r.keys(table, ck, ("value", "when"), ("value",))
        return r.number(table["value"], join(ck, "value"))

    cases = read_cases(r, rt["cases"], join(rk, "cases"), place, value)
    default = r.number(rt.get("default", 1.0), join(rk, "default"))
    reads = tuple(dict.fromkeys(t.subject for c in cases for t in c.terms() if t.kind == "quantity"))
    return _TermSpec(tuple(metric_names), weight, (cases, default), {}, tk, reads)


def _rule(r: Reader, term: _TermSpec, quantities: Mapping[str, Quantity]) -> Any:
    if isinstance(term.rule, str):
        wanted = {q: quantities[q] for q in term.reads}
        try:
            return reward_rule(term.rule, quantities=wanted or None, **term.parameters)
        except HrcoptError as exc:
            raise r.fail(join(term.key, "parameters"), f"parameters of rule {term.rule!r} ({exc})", term.parameters) from None
    cases, default = term.rule
    return ComparisonRule(cases, default, tuple(quantities[q] for q in term.reads))


def _check_time_per_unit(r: Reader, specs: Mapping[str, QuantitySpec], metric_sets: Mapping[str, MetricSet],
                         agents: list[Agent], behaviour: Mapping[str, Any], order: str) -> None:
    """Eq. 15 averages over the actions of the agents before the robot, weighted by their
    behaviour: the file must say it."""
    for qn, spec in specs.items():
        if spec.time_per_unit_of is None:
            continue
        qk = join(join("quantities", qn), "expected_time_per_unit")
        robots = [k for k, a in enumerate(agents) if a.kind == "robot"]
        if order != "sequential" or len(robots) != 1 or robots[0] == 0:
            raise r.fail(qk, f"a sequential scenario with one robot acting after the agents it observes: quantity {qn!r} "
                         "(Eq. 15) averages over their actions", show=False)
        for a in agents[: robots[0]]:
            if a.name not in behaviour:
                raise r.fail(join("behaviour", a.name), f"the action probabilities of {a.name!r}: quantity {qn!r} "
                             "(Eq. 15) weighs its actions by them", show=False)


def _tie_break(r: Reader, head: Mapping[str, Any], agents: Sequence[Agent]) -> TieBreak:
    """``scenario.tie_break``: how d_{M,S} chooses among equally good actions (:class:`TieBreak`:
    ``first``, the default, ``prefer-wait``, ``random`` with ``scenario.tie_seed``, or a list of
    action names, those first); ``scenario.tie_seed`` only with ``random``."""
    value = head.get("tie_break", "first")
    seed = head.get("tie_seed")
    if isinstance(value, list):
        known = [a for agent in agents for a in agent.action_names]
        names = r.names(value, "scenario.tie_break", "an action name")
        for k, name in enumerate(names):
            if name not in known:
                raise r.fail(join("scenario.tie_break", k), f"an action of an agent ({', '.join(dict.fromkeys(known))})", name)
        if not names:
            raise r.fail("scenario.tie_break", "at least one action name", value)
        rule: Any = tuple(names)
    else:
        rule = r.string(value, "scenario.tie_break", TIE_RULES)
    if seed is not None and rule != "random":
        raise r.fail("scenario.tie_seed", "tie_break = \"random\" (tie_seed seeds its draws)", seed)
    return TieBreak(rule, r.integer(seed, "scenario.tie_seed", 0) if seed is not None else 0)


def _check_task(r: Reader, scenario: Scenario) -> None:
    """The task can be played (some legal action for every agent in every state it reaches, not
    complete from the start) and completed (some sequence of actions completes it). Checked
    when the states, (units + 1) x 2^flags at most, are few enough to list."""
    from hrcopt.methods.tabular import MAX_STATES

    spec = scenario.task_spec
    assert spec is not None
    if (spec.units + 1) * 2 ** len(spec.flags) > MAX_STATES:
        return
    table = scenario.task.table  # made once, kept by the task
    reached, frontier = {0}, [0]
    while frontier:
        state = frontier.pop()
        for leaf in table.leaves[table.node_state[table.leaves] == state]:
            nxt = int(table.next_state[leaf])
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    if table.done not in reached:
        raise r.fail("task", "a task that some sequence of actions completes: none does from the first state (see "
                     "task.effects, task.legal and task.complete)", show=False)


def _check(r: Reader, scenario: Scenario) -> None:
    """The iteration checker (:mod:`hrcopt.core.checker`) on the iteration of every state the
    task can reach when its G reads the state (else on the first state's, the same in every
    state), with every metric set and the quantities it reads."""
    from hrcopt.core.checker import iteration_problems, metric_set_problems

    states = [scenario.initial_state()]
    if scenario.task_spec is not None and scenario.constraint.reads_state:
        states = list(scenario.task.table.states)
    robots = {}
    for set_name, metrics in scenario.metric_sets.items():
        robots[set_name] = scenario.robot(metrics)
    seen = set()
    for state in states:
        iteration = state.iteration()
        if iteration in seen:
            continue
        seen.add(iteration)
        problems = iteration_problems(iteration)
        if problems:
            raise r.fail("agents", f"an iteration the checker accepts in state {state!r}: " + "; ".join(problems[:3]),
                         show=False)
        for set_name, robot in robots.items():
            try:
                with_quantities = robot.iteration(state)
            except HrcoptError as exc:
                raise r.fail(join("metric_sets", set_name), f"quantities its robot can compute in state {state!r} "
                             f"({exc})", show=False) from None
            problems = metric_set_problems(scenario, robot.metrics, with_quantities)
            if problems:
                raise r.fail(join("metric_sets", set_name), f"rewards and utilities the checker accepts in state {state!r}: "
                             + "; ".join(problems[:3]), show=False)


# ---------------------------------------------------------------------------------------------
# Files


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. A bare name (``assembly_c3``) is looked up among the
    scenarios shipped with hrcopt. A file with ``extends`` is read over the file it names
    (:func:`read_document`). A file with a ``[task]`` table registers its task under the
    scenario's name (:func:`hrcopt.tasks.register_task`), so that whatever names tasks (the
    PettingZoo environment, the service) can make it."""
    source = str(path)
    document, bases = _read(_scenario_path(path), source, ())
    try:
        scenario = parse_scenario(document, source)
    except ScenarioError as exc:
        if not bases:
            raise
        raise ScenarioError(f"{exc} (the file extends {' -> '.join(bases)}: the key may be set there)") from None
    if scenario.multi_turn:
        register_scenario_task(scenario)
    return scenario


def read_document(path: str | Path) -> dict[str, Any]:
    """A scenario file as a TOML document (a bare name is a shipped file), read over the file
    its top-level ``extends = "FILE"`` names (relative to its folder), itself read the same
    way: a table the two files both have is merged key by key, the file's own keys first;
    any other value the file gives (a number, a string, an array such as ``agents``) replaces
    the base's. A human-model file a base names (``behaviour.AGENT = "model.json"``) stays
    relative to the base. A missing base and a file that extends itself, directly or not,
    are refused naming the file and its ``extends``."""
    return _read(_scenario_path(path), str(path), ())[0]


def _scenario_path(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists() and not p.suffix and (SCENARIO_DIR / f"{p.name}.toml").exists():
        return SCENARIO_DIR / f"{p.name}.toml"
    return p


def _read(p: Path, source: str, chain: tuple[tuple[Path, str], ...]) -> tuple[dict[str, Any], list[str]]:
    """The document of ``p`` over its bases, and the bases' names; ``chain``: the files that
    extend ``p`` (resolved, named), outermost first."""
    shipped = ", ".join(sorted(f.stem for f in SCENARIO_DIR.glob("*.toml")))
    text = read_text(p, ScenarioError, f"expected an existing scenario file (or a shipped one: {shipped})", "TOML")
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(one_line(f"{source}: expected valid TOML: {exc}")) from None
    if "extends" not in document:
        return document, []
    r = Reader(source)
    name = r.string(document.pop("extends"), "extends")
    target = p.parent / name
    chain = (*chain, (p.resolve(), source))
    seen = [resolved for resolved, _ in chain]
    if target.resolve() in seen:
        cycle = [named for _, named in chain[seen.index(target.resolve()):]]
        raise r.fail("extends", f"a file that does not extend this one again (a cycle: {' -> '.join([*cycle, cycle[0]])})",
                     name)
    if not target.is_file():
        raise r.fail("extends", f"an existing scenario file (its path relative to the folder of {source})", name)
    base, bases = _read(target, str(target), chain)
    behaviour = base.get("behaviour")
    if isinstance(behaviour, dict):  # a human-model file named by the base is relative to the base
        for agent, model in behaviour.items():
            if isinstance(model, str):
                behaviour[agent] = str(target.resolve().parent / model)
    return _over(document, base), [str(target), *bases]


def _over(own: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    """``own`` read over ``base``: a table of both merged key by key (own keys first), any
    other value of ``own`` in place of the base's."""
    merged = {k: _over(v, base[k]) if isinstance(v, dict) and isinstance(base.get(k), dict) else v for k, v in own.items()}
    merged.update((k, v) for k, v in base.items() if k not in own)
    return merged


#: The task names registered from scenario files (a later file of the same name replaces them).
SCENARIO_TASKS: set[str] = set()


def register_scenario_task(scenario: Scenario) -> None:
    """Register the scenario's task by its name: ``get_task(name, units=..., durations=...,
    behaviour=..., iteration_time=...)`` makes it with those parameters. A name of a built-in
    task is refused."""
    from hrcopt.tasks import TASKS, register_task

    if scenario.name in TASKS and scenario.name not in SCENARIO_TASKS:
        raise ScenarioError(f"{scenario.source}: scenario.name: expected a name other than the tasks already registered "
                            f"({', '.join(sorted(set(TASKS) - SCENARIO_TASKS))}), got {scenario.name!r}")

    def factory(**parameters: Any) -> Any:
        return (scenario.with_parameters(**parameters) if parameters else scenario).task

    register_task(scenario.name, factory, replace=True)
    SCENARIO_TASKS.add(scenario.name)


def shipped_scenarios() -> dict[str, Path]:
    """The scenario files shipped with hrcopt, by name."""
    return {f.stem: f for f in sorted(SCENARIO_DIR.glob("*.toml"))}


__all__ = ["Reader", "SCENARIO_DIR", "load_scenario", "parse_scenario", "read_document", "register_scenario_task",
           "shipped_scenarios"]
