"""A robot's policy over a whole task as a table: its reaction at every decision legal play
reaches (the state at the iteration's start and the actions observed in the iteration), the
utility of each of its actions there, and, where equally good actions tied, the rule that chose
and the exact value of every tied branch; written as plain data (JSON, CSV) and read back in as
a robot that plays it.

* :func:`robot_policy`: the framework's robot (d_{M,S} of Eq. 6 every turn, under a metric
  set): the utilities are Eq. 12's; a tied branch is worth the task's exact expected time
  when that one decision takes it (every other decision as the robot's), so a tie that the
  utilities cannot see (a wait and a hand-over both at U = 0) shows what it costs.
* :func:`optimal_policy`: the Bellman method's robot (Eq. 8): the value of an action is its
  expected cost to complete the task; ties are the actions of equal cost.
* :func:`read_policy`: a policy document (:meth:`PolicyTable.document`, ``hrcopt policy
  --json``) as a :class:`PolicyTable` on a task: a chooser for the turn loop, whose slot per
  decision node the exact evaluator and the Monte Carlo engine take as any robot's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcopt.core.task import Turn, read_state, write_state
from hrcopt.errors import HrcoptError, InvalidGameError
from hrcopt.methods.tabular import TaskTable
from hrcopt.sim.exact import evaluate

TIME = "time_to_completion"
#: How the optimal robot's ties go (:func:`hrcopt.methods.bellman.solve_task`): to the shorter
#: game, then to the action its policy iteration found first.
BELLMAN_TIES = "bellman"
#: The policy document's format version (``hrcopt policy --json``).
POLICY_FORMAT = 1


@dataclass(frozen=True)
class PolicyRow:
    """One decision of the robot: the ``state`` at the iteration's start (as the task writes
    it), the actions ``observed`` before it in the iteration, the acting ``agent``, its
    ``action``, the ``values`` of its legal actions (``value``: what they are, Eq. 12's
    utility or the expected cost to complete) and, when several were equally good, ``tie``:
    the rule that chose and each tied branch's exact value."""

    state: Mapping[str, Any]
    observed: Mapping[str, str]
    agent: str
    action: str
    values: Mapping[str, float]
    tie: Mapping[str, Any] | None = None

    def document(self) -> dict[str, Any]:
        return {"state": dict(self.state), "observed": dict(self.observed), "agent": self.agent, "action": self.action,
                "values": {a: _number(v) for a, v in self.values.items()}, "tie": tie_document(self.tie)}


@dataclass(frozen=True, eq=False)
class PolicyTable:
    """A robot's policy on ``table`` (the task in array form): ``policy[n]`` the slot chosen at
    every decision node, ``rows`` one :class:`PolicyRow` per decision node (the table's
    order), ``value`` what a row's values are (``"utility"``: Eq. 12; ``"expected_cost"``:
    the cost to complete the task, Eq. 8), ``branch_value`` what a tied branch's value is.
    Called with a turn, it plays the policy (a chooser)."""

    name: str
    table: TaskTable
    policy: np.ndarray
    rows: tuple[PolicyRow, ...]
    value: str
    branch_value: str

    def __call__(self, turn: Turn) -> str:
        n = self.table.node(turn.start, turn.actions)
        return self.table.legal[n][int(self.policy[n])]

    @property
    def ties(self) -> tuple[PolicyRow, ...]:
        """The decisions a tie decided."""
        return tuple(r for r in self.rows if r.tie is not None)

    def document(self) -> dict[str, Any]:
        """The policy as plain JSON data (``hrcopt policy --json``), read back by :func:`read_policy`."""
        return {"format": POLICY_FORMAT, "task": getattr(self.table.task, "name", None), "robot": self.name,
                "value": self.value, "branch_value": self.branch_value, "decisions": [r.document() for r in self.rows]}

    def csv_rows(self) -> list[dict[str, Any]]:
        """One flat row per decision (``hrcopt policy --csv``): the state's keys, ``observed``
        (agent=action;...), the agent, the action, ``value_<action>`` per action of the agent and
        ``tie`` (rule: action=value;... of the tied branches, empty without a tie)."""
        acting = {r.agent for r in self.rows}
        order = [a for agent in self.table.task.agents if agent.name in acting for a in agent.action_names]
        out = []
        for r in self.rows:
            row: dict[str, Any] = dict(r.state)
            row["observed"] = ";".join(f"{k}={v}" for k, v in r.observed.items())
            row["agent"], row["action"] = r.agent, r.action
            for a in dict.fromkeys(order):
                row[f"{self.value}_{a}"] = _number(r.values[a]) if a in r.values else ""
            row["tie"] = "" if r.tie is None else r.tie["rule"] + ": " + ";".join(
                f"{a}={_number(v)}" for a, v in r.tie["branches"].items())
            out.append(row)
        return out


def _number(value: float) -> float | str:
    """A value as JSON writes it: a finite number, else ``"inf"`` / ``"-inf"``."""
    v = float(value)
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")


def tie_document(tie: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """A row's tie as plain JSON data: the rule and each tied branch's value."""
    if tie is None:
        return None
    return {"rule": tie["rule"], "branches": {a: _number(v) for a, v in tie["branches"].items()}}


def _observed(table: TaskTable, n: int) -> dict[str, str]:
    turn = table.turns[n]
    return dict(zip(turn.iteration.agent_names, turn.actions))


def _branch_time(table: TaskTable, p: np.ndarray, policy: np.ndarray, n: int, slot: int) -> float:
    """The exact expected time of the task when decision node ``n`` takes ``slot`` and every
    other decision follows ``policy`` (inf when that policy never completes the task)."""
    changed = policy.copy()
    changed[n] = slot
    try:
        return float(evaluate(table, p, changed, (TIME,)).mean)
    except HrcoptError:
        return math.inf


def robot_policy(table: TaskTable, robot: Any, p: np.ndarray, name: str | None = None) -> PolicyTable:
    """The framework's robot (:class:`~hrcopt.tasks.decisions.FrameworkRobot`) on ``table``
    against the humans' probabilities ``p`` (:meth:`TaskTable.chance_probabilities`): its
    decision at every decision node with the utility (Eq. 12) of each legal action; at a tie,
    the exact expected time of the task with each tied branch taken there."""
    policy = table.policy_from(robot)
    rows = []
    for n in table.decisions:
        turn = table.turns[n]
        d = robot.decision_after(turn.start, turn.given)
        legal = table.legal[n]
        tie = None
        if d.tie is not None:
            branches = {a: _branch_time(table, p, policy, int(n), legal.index(a)) for a in d.alternatives}
            tie = {"rule": d.tie_break, "branches": branches}
        rows.append(PolicyRow(write_state(table.task, turn.start), _observed(table, n), d.agent, d.action,
                              {a: d.utilities[a] for a in legal}, tie))
    return PolicyTable(name or robot.name, table, policy, tuple(rows), "utility", "expected_time")


def optimal_policy(robot: Any, p: np.ndarray, tol: float = 1e-9) -> PolicyTable:
    """The optimal robot (:class:`~hrcopt.sim.optimal.OptimalRobot`, Eq. 8) as a policy table:
    each legal action's expected cost to complete the task (the objective's, sum_m eps_m M_m);
    the actions within ``tol`` (relative) of the least are a tie, which the Bellman method
    breaks (:data:`BELLMAN_TIES`: toward the shorter game, then the action its policy
    iteration found first)."""
    from hrcopt.methods.bellman import action_costs

    table, plan = robot.table, robot.plan
    rows = []
    for n, (costs, tied) in action_costs(table, p, table.cost(robot.weights), plan.values, tol).items():
        turn = table.turns[n]
        tie = {"rule": BELLMAN_TIES, "branches": {a: costs[a] for a in tied}} if len(tied) > 1 else None
        rows.append(PolicyRow(write_state(table.task, turn.start), _observed(table, n), turn.agent_name,
                              table.legal[n][int(plan.policy[n])], costs, tie))
    return PolicyTable(robot.name, table, plan.policy, tuple(rows), "expected_cost", "expected_cost")


def read_policy(table: TaskTable, document: Any, source: str = "the policy", name: str | None = None) -> PolicyTable:
    """The robot a policy document describes (:meth:`PolicyTable.document`), on ``table``, named
    ``name`` (default: the robot the document names): every decision node of the table must
    have its row (the state, the actions observed) and each row's action must be legal there;
    InvalidGameError names what is wrong."""
    if not isinstance(document, Mapping) or not isinstance(document.get("decisions"), list):
        raise InvalidGameError(f"{source}: expected a policy document (hrcopt policy --json): an object with "
                               "\"decisions\", a list of {state, observed, action}")
    if document.get("format", POLICY_FORMAT) != POLICY_FORMAT:
        raise InvalidGameError(f"{source}: format: expected {POLICY_FORMAT}, got {document.get('format')!r}")
    policy = np.full(table.n_nodes, -1, dtype=np.int64)
    rows = []
    for k, row in enumerate(document["decisions"]):
        where = f"{source}: decisions[{k}]"
        if not isinstance(row, Mapping) or not isinstance(row.get("observed"), Mapping) or not isinstance(row.get("action"), str):
            raise InvalidGameError(f"{where}: expected an object with state, observed (agent -> action) and action")
        try:
            state = read_state(table.task, row.get("state"))
        except HrcoptError as exc:
            raise InvalidGameError(f"{where}.state: {exc}") from None
        observed = dict(row["observed"])
        names = [a.name for a in table.task.agents]
        actions = tuple(observed[a] for a in names[: len(observed)] if a in observed)
        if len(actions) != len(observed):
            raise InvalidGameError(f"{where}.observed: expected the actions of the agents who act first, in order "
                                   f"({', '.join(names)}), got {observed}")
        try:
            n = table.node(state, actions)
        except HrcoptError as exc:
            raise InvalidGameError(f"{where}: {exc}") from None
        legal = table.legal[n]
        if row["action"] not in legal:
            raise InvalidGameError(f"{where}.action: expected an action legal there ({', '.join(legal)}), got {row['action']!r}")
        if policy[n] >= 0:
            raise InvalidGameError(f"{where}: expected each decision once; state {dict(row['state'])} after {observed} is twice")
        policy[n] = legal.index(row["action"])
        given_values = row.get("values")
        values: Mapping[str, Any] = given_values if isinstance(given_values, Mapping) else {}
        rows.append((int(n), PolicyRow(write_state(table.task, state), observed, table.turns[n].agent_name, row["action"],
                                       {a: float(v) for a, v in values.items()}, row.get("tie"))))
    missing = [n for n in table.decisions if policy[n] < 0]
    if missing:
        turn = table.turns[missing[0]]
        raise InvalidGameError(f"{source}: expected a decision for every decision of the task; none for state "
                               f"{write_state(table.task, turn.start)} after {_observed(table, missing[0])} "
                               f"({len(missing)} missing)")
    rows.sort(key=lambda item: item[0])
    policy.setflags(write=False)
    return PolicyTable(name or str(document.get("robot") or "policy"), table, policy, tuple(r for _, r in rows),
                       str(document.get("value", "utility")), str(document.get("branch_value", "expected_time")))


__all__ = ["BELLMAN_TIES", "POLICY_FORMAT", "PolicyRow", "PolicyTable", "optimal_policy", "read_policy", "robot_policy", "tie_document"]
