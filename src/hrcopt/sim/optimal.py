"""The best possible robot for the assembly task: the puzzle as a Markov decision process
solved exactly by the Bellman method (Eq. 8).

C3 (Eq. 14, 15) picks one of two fixed reaction tables, C1 or C2, once per game. The
framework also allows a Bellman method, so here the robot may react differently in every
state of the puzzle:

* **State** at the human's turn: ``(placed, wrong)``, the cubes correctly placed
  (0..N-1) and whether a wrong cube is on the board; plus one absorbing state, *complete*.
* **Robot's choice** in a state: a whole *reaction*, one robot action per human action
  (3^3 = 27 reactions). Choosing a reaction before the human moves is the same as choosing
  the robot action after seeing it: each human action's branch is chosen on its own. So the
  decision points are ``(placed, wrong, human action)``, as in
  :class:`hrcopt.sim.policy.ReactionPolicy`.
* **Transitions**: the rules of :class:`hrcopt.tasks.assembly.Board` (DESIGN.md section 2):
  the human acts; a human g that completes the puzzle ends the game at once (the robot does
  not act); otherwise the robot reacts; the game ends when the puzzle is complete (no wrong
  cube on the board).
* **Cost** of an iteration: a weighted sum of additive metrics of the catalogue
  :mod:`hrcopt.metrics`, each measured on the iteration played (``eps_m`` of Eq. 7):
  by default the time to completion, t_h[a] + t_r[r] (the robot's part only if it acted).

The problem is a stochastic shortest path problem (gamma = 1). A policy that never completes
the puzzle (one that leaves a wrong cube in place, say) is *improper*: the solver only ever
returns proper policies, so no policy can win by stopping the game early. With 0 s passes,
or a weight on errors only, an improper policy can cost nothing (a human pass answered by a
robot pass, forever); to exclude those, the solver breaks ties between equally good
policies by the expected number of iterations (a cost of ``tie_break`` per iteration, 1e-9
by default), which also makes every improper policy infinitely costly. It runs policy
iteration from C1 (corrected at once on a board with a wrong cube: proper from every state)
with :func:`hrcopt.methods.bellman.policy_evaluation` (the exact linear system), goes on with
the unperturbed costs while a proper policy still improves, and then checks the Bellman
optimality equation of the *unperturbed* costs at the policy's exact values: a proper policy
whose costs solve Bellman's equation is optimal among proper policies (Bertsekas and Yu 2016,
SSP under weak conditions).

Two correction rules (``correction``): "immediate", the paper's (Sec. 5.1: the robot corrects
the human's wrong move; C1, C2 and C3 all answer b with c), and "deferred", the task's
minimum (no wrong cube at completion). Only the second lets the optimum depend on the state,
and it leans on Board's one-wrong-cube abstraction (see docs/optimal.md).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hrcopt.core.agents import check_duration
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.methods.bellman import TabularMDP, policy_evaluation, policy_iteration, q_values
from hrcopt.metrics import assembly_record, get_metric
from hrcopt.sim.policy import ReactionPolicy, case_policy
from hrcopt.tasks.assembly import ROBOT_ACTIONS, Board, Durations, PlayedIteration

#: The 27 whole reactions: index -> (robot action index for human g, for w, for b).
REACTIONS: tuple[tuple[int, int, int], ...] = tuple(itertools.product(range(3), repeat=3))
REACTION_INDEX = {r: k for k, r in enumerate(REACTIONS)}

#: Metrics of the catalogue whose value over a game is the sum of their values over its
#: iterations: only those can be stage costs of an MDP.
ADDITIVE_METRICS = (
    "time_to_completion",
    "number_of_human_errors",
    "number_of_robot_errors",
    "number_of_actions",
    "effort",
    "human_idle_time",
)
#: How soon a wrong cube must go. "immediate": the robot's next action corrects it (Sec. 5.1:
#: "The robot will correct the human's move if this move is wrong"; C1, C2 and C3 all do).
#: "deferred": any time before completion, under Board's rules (a wrong cube takes one of the
#: N places; another error on a board that already has one changes nothing).
CORRECTIONS = ("immediate", "deferred")

#: Short names accepted for the catalogue's names.
METRIC_ALIASES = {"time": "time_to_completion", "human_errors": "number_of_human_errors", "errors": "number_of_human_errors",
                  "robot_errors": "number_of_robot_errors", "actions": "number_of_actions"}


def _metric_name(name: str) -> str:
    name = METRIC_ALIASES.get(name, name)
    get_metric(name)  # UnknownNameError for a name outside the catalogue
    if name not in ADDITIVE_METRICS:
        raise UnknownNameError(
            f"metric {name!r} is not a sum over iterations, so it cannot be an MDP cost; expected one of {', '.join(ADDITIVE_METRICS)}"
        )
    return name


@dataclass(frozen=True)
class Objective:
    """What the robot minimises: ``sum_m eps_m * E[metric m over the game]`` (Eq. 7's weights
    {eps}), metrics named as in :mod:`hrcopt.metrics` (or ``time``, ``human_errors``...).
    The default is the time to completion alone (Eq. 16's quantity)."""

    weights: Mapping[str, float] = field(default_factory=lambda: {"time_to_completion": 1.0})

    def __post_init__(self) -> None:
        if not self.weights:
            raise InvalidGameError("an objective needs at least one metric weight, got none")
        clean: dict[str, float] = {}
        for name, eps in dict(self.weights).items():
            metric = _metric_name(name)
            try:
                value = float(eps)
            except (TypeError, ValueError):
                raise InvalidGameError(f"weight of metric {name!r} must be a number >= 0, got {eps!r}") from None
            if not math.isfinite(value) or value < 0:
                raise InvalidGameError(f"weight of metric {name!r} must be a finite number >= 0, got {eps!r}")
            clean[metric] = clean.get(metric, 0.0) + value
        if not any(v > 0 for v in clean.values()):
            raise InvalidGameError(f"at least one metric weight must be > 0, got {dict(self.weights)}")
        object.__setattr__(self, "weights", clean)

    @classmethod
    def parse(cls, specs: list[str] | tuple[str, ...] | None) -> Objective:
        """From ``["time_to_completion=1", "human_errors=30"]`` (the CLI's ``--weight``)."""
        if not specs:
            return cls()
        weights: dict[str, float] = {}
        for spec in specs:
            name, sep, value = str(spec).partition("=")
            if not sep:
                raise InvalidGameError(f"a weight is written metric=eps (e.g. human_errors=30), got {spec!r}")
            try:
                weights[name.strip()] = weights.get(name.strip(), 0.0) + float(value)
            except ValueError:
                raise InvalidGameError(f"weight of metric {name.strip()!r} must be a number, got {value!r}") from None
        return cls(weights)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.weights.items())))

    def label(self) -> str:
        return " + ".join(f"{eps:g}*{name}" for name, eps in self.weights.items())

    def iteration_cost(self, durations: Durations, human: str, robot_action: str | None) -> float:
        """The cost of one played iteration (the human's action, the robot's reaction or None
        when the human completed the puzzle), measured by the catalogue's metrics."""
        time = durations.human_time(human) + (durations.robot_time(robot_action) if robot_action is not None else 0.0)
        record = assembly_record([PlayedIteration(human, robot_action, time)], durations)
        return float(sum(eps * get_metric(name).measure(record) for name, eps in self.weights.items() if eps))


TIME = Objective()


def _check_cubes(cubes: object) -> int:
    if isinstance(cubes, bool) or not isinstance(cubes, (int, np.integer)) or cubes < 1:
        raise InvalidGameError(f"cubes must be an integer >= 1, got {cubes!r}")
    return int(cubes)


def pass_durations(durations: Durations, human_pass_time: float | None = None, robot_pass_time: float | None = None) -> Durations:
    """``durations`` with the human's and/or the robot's wait set to the given seconds (Sec. 5.4:
    0 s; the real experiment of Sec. 5.3: the human's turn lasts 20 s, pass or not)."""
    human, robot_ = list(durations.human), list(durations.robot)
    for value, times, who in ((human_pass_time, human, "human"), (robot_pass_time, robot_, "robot")):
        if value is None:
            continue
        times[1] = check_duration(value, f"{who} pass time")
    return Durations(tuple(human), tuple(robot_))


@dataclass(frozen=True)
class AssemblyStructure:
    """What does not depend on the human model: the states, and for each state, human action
    and robot action the next state and the cost of the iteration.

    ``next_state[s, h, r]`` and ``cost[s, h, r]``; the state index of board (placed, wrong) is
    ``2 * placed + wrong``, the terminal state is ``2 * cubes``."""

    cubes: int
    durations: Durations
    objective: Objective = TIME
    correction: str = "immediate"

    def __post_init__(self) -> None:
        _check_cubes(self.cubes)
        if self.correction not in CORRECTIONS:
            raise UnknownNameError(f"unknown correction rule {self.correction!r}; expected one of {', '.join(CORRECTIONS)}")

    @property
    def n_states(self) -> int:
        return 2 * self.cubes + 1

    @property
    def terminal_state(self) -> int:
        return 2 * self.cubes

    def state_index(self, placed: int, wrong: bool) -> int:
        return 2 * int(placed) + int(bool(wrong))

    def board(self, state: int) -> Board:
        return Board(self.cubes, state // 2, bool(state % 2))

    @cached_property
    def _tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.cubes
        nxt = np.zeros((2 * n, 3, 3), dtype=np.int64)
        cost = np.zeros((2 * n, 3, 3))
        robot_acted = np.zeros((2 * n, 3), dtype=bool)
        for s in range(2 * n):
            board = self.board(s)
            for h, human in enumerate(HUMAN_ACTIONS):
                after = board.after_human(human)
                if after.complete:
                    nxt[s, h, :] = self.terminal_state
                    cost[s, h, :] = self.objective.iteration_cost(self.durations, human, None)
                    continue
                robot_acted[s, h] = True
                for r, robot_action in enumerate(ROBOT_ACTIONS):
                    final = after.after_robot(robot_action)
                    nxt[s, h, r] = self.terminal_state if final.complete else self.state_index(final.placed, final.wrong)
                    cost[s, h, r] = self.objective.iteration_cost(self.durations, human, robot_action)
        return nxt, cost, robot_acted

    @property
    def next_state(self) -> np.ndarray:
        return self._tables[0]

    @property
    def cost(self) -> np.ndarray:
        return self._tables[1]

    @property
    def robot_acts(self) -> np.ndarray:
        """``robot_acts[s, h]``: False where the human's action completes the puzzle."""
        return self._tables[2]

    def mdp(self, model: HumanModel, per_iteration: float = 0.0) -> TabularMDP:
        """The TabularMDP of Eq. 8 for this human: actions are the 27 reactions, rewards are
        minus the expected cost of the iteration (plus ``per_iteration`` cost)."""
        p = model.as_array()
        n_live = 2 * self.cubes
        reactions = np.array(REACTIONS)  # [a, h] -> r
        transitions = np.zeros((len(REACTIONS), self.n_states, self.n_states))
        rewards = np.zeros((len(REACTIONS), self.n_states))
        live = np.arange(n_live)
        for h in range(3):
            if p[h] == 0.0:
                continue
            r = reactions[:, h]  # [a]
            targets = self.next_state[live[None, :], h, r[:, None]]  # [a, s]
            a_idx = np.repeat(np.arange(len(REACTIONS)), n_live)
            np.add.at(transitions, (a_idx, np.tile(live, len(REACTIONS)), targets.ravel()), p[h])
            rewards[:, :n_live] -= p[h] * self.cost[live[None, :], h, r[:, None]]
        rewards[:, :n_live] -= per_iteration
        transitions[:, self.terminal_state, self.terminal_state] = 1.0
        terminal = np.zeros(self.n_states, dtype=bool)
        terminal[self.terminal_state] = True
        return TabularMDP(transitions, rewards, terminal, gamma=1.0, available=self.available)

    @cached_property
    def available(self) -> np.ndarray | None:
        """``available[a, s]``: with ``correction="immediate"`` the robot's next action after a
        human error is c (on a clean board the reaction to b is c; a board that still has a
        wrong cube, which such a robot never leaves, allows only c); None: every reaction."""
        if self.correction == "deferred":
            return None
        c = ROBOT_ACTIONS.index("c")
        reactions = np.array(REACTIONS)
        mask = np.ones((len(REACTIONS), self.n_states), dtype=bool)
        clean = np.arange(0, 2 * self.cubes, 2)
        dirty = clean + 1
        mask[:, clean] = (reactions[:, 2] == c)[:, None]
        mask[:, dirty] = np.all(reactions == c, axis=1)[:, None]
        return mask


def table_from_reactions(reactions: Mapping[str, str], cubes: int) -> np.ndarray:
    """The state-independent reaction table (C1, C2, C3) as ``table[placed, wrong, h]``."""
    try:
        row = [ROBOT_ACTIONS.index(reactions[h]) for h in HUMAN_ACTIONS]
    except (KeyError, ValueError):
        raise InvalidGameError(f"a reaction table maps each of g, w, b to one of g, w, c; got {dict(reactions)!r}") from None
    return np.broadcast_to(np.array(row, dtype=np.int64), (cubes, 2, 3)).copy()


def _policy_of_table(table: np.ndarray) -> np.ndarray:
    """Reaction index per state (the MDP's action) from ``table[placed, wrong, h]``."""
    flat = np.asarray(table, dtype=np.int64).reshape(-1, 3)
    return np.append(flat @ np.array([9, 3, 1]), 0)  # REACTIONS is itertools.product order


def _table_of_policy(policy: np.ndarray, cubes: int) -> np.ndarray:
    return np.array([REACTIONS[int(a)] for a in policy[: 2 * cubes]], dtype=np.int64).reshape(cubes, 2, 3)


def evaluate_table(structure: AssemblyStructure, model: HumanModel, table: np.ndarray) -> float:
    """Exact expected cost of a game under a reaction table, from the empty board (the linear
    system of :func:`policy_evaluation` on the states the table reaches; the others, which a
    game never visits, are made absorbing). InvalidGameError if it never completes the puzzle."""
    table = np.asarray(table, dtype=np.int64)
    reached = reachable_states(structure, model, table)
    mdp = structure.mdp(model)
    restricted = TabularMDP(mdp.transitions, mdp.rewards, mdp.terminal | ~reached, mdp.gamma)  # any table
    return float(-policy_evaluation(restricted, _policy_of_table(table))[0])


@dataclass(frozen=True)
class OptimalPolicy:
    """The solver's answer: ``table[placed, wrong, h]`` (robot action index, ROBOT_ACTIONS
    order) and ``cost_to_go[s]`` (expected cost from state s, exact), with the Bellman
    residual that certifies it and the policy-iteration count."""

    structure: AssemblyStructure
    model: HumanModel
    table: np.ndarray
    cost_to_go: np.ndarray
    residual: float
    iterations: int

    @property
    def cubes(self) -> int:
        return self.structure.cubes

    @property
    def expected_cost(self) -> float:
        """Expected cost of a whole game (from the empty board)."""
        return float(self.cost_to_go[0])

    def reaction(self, placed: int, wrong: bool, human_action: str) -> str:
        """The robot's action after ``human_action`` with ``placed`` cubes and a wrong cube or not."""
        if human_action not in HUMAN_ACTIONS:
            from hrcopt.errors import UnknownActionError

            raise UnknownActionError(f"unknown human action {human_action!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
        if not 0 <= placed < self.cubes:
            raise InvalidGameError(f"placed must be in 0..{self.cubes - 1} for a {self.cubes}-cube puzzle, got {placed!r}")
        return ROBOT_ACTIONS[int(self.table[placed, int(bool(wrong)), HUMAN_ACTIONS.index(human_action)])]

    def decision_points(self) -> list[dict]:
        """Every (cubes placed, wrong cube on board, human action) where the robot acts, with
        its action (the human g that completes the puzzle has no reaction)."""
        rows = []
        for placed in range(self.cubes):
            for wrong in (False, True):
                s = self.structure.state_index(placed, wrong)
                for h, human in enumerate(HUMAN_ACTIONS):
                    if self.structure.robot_acts[s, h]:
                        rows.append({"cubes_placed": placed, "wrong_cube": wrong, "human_action": human,
                                     "robot_action": ROBOT_ACTIONS[int(self.table[placed, int(wrong), h])]})
        return rows

    @property
    def policy(self) -> ReactionPolicy:
        """The policy as a :class:`~hrcopt.sim.policy.ReactionPolicy`, for the exact evaluator
        (:func:`hrcopt.sim.exact.exact_time`) and the Monte Carlo engine."""
        return ReactionPolicy(self.table, "optimal")


def solve(
    cubes: int,
    durations: Durations,
    model: HumanModel,
    objective: Objective = TIME,
    tol: float = 1e-9,
    tie_break: float = 1e-9,
    structure: AssemblyStructure | None = None,
    max_iterations: int = 1000,
    correction: str = "immediate",
) -> OptimalPolicy:
    """The optimal state-dependent robot policy: minimum expected ``objective`` (Eq. 8 with
    costs, gamma = 1) over every proper deterministic policy.

    Policy iteration from C1 on costs + ``tie_break`` per iteration (exact evaluation by the
    linear system; a state's action changes only when that improves it by more than ``tol``
    relative), then the certificate: at the policy's exact unperturbed costs V,
    ``max_s (V(s) - min_a Q(s, a)) / max(1, V(s))``, the ``residual`` (about 1e-16 on the
    paper's grid; InvalidGameError above max(10 tol, 1e-6)). Before it, policy iteration goes on
    with the unperturbed costs as long as a proper policy improves a state by more than ``tol``."""
    cubes = _check_cubes(cubes)
    if structure is None:
        structure = AssemblyStructure(cubes, durations, objective, correction)
    elif (structure.cubes, structure.durations, structure.objective, structure.correction) != (cubes, durations, objective, correction):
        raise InvalidGameError("the given structure is for another puzzle, durations, objective or correction rule")
    if not (tie_break >= 0 and tol > 0):
        raise InvalidGameError(f"tol must be > 0 and tie_break >= 0, got tol={tol!r}, tie_break={tie_break!r}")
    primary = structure.mdp(model)
    perturbed = structure.mdp(model, per_iteration=tie_break) if tie_break > 0 else primary
    live = ~primary.terminal
    # Start from C1 corrected: C1's reactions on a board without a wrong cube, "correct" after
    # any human action on a board with one. It completes the puzzle from every state (C1
    # itself may not from a state it never reaches: a wrong cube at N-1 placed cubes and a
    # human who never errs again), and policy iteration keeps a policy proper.
    start = table_from_reactions({"g": "g", "w": "g", "b": "c"}, cubes)
    start[:, 1, :] = ROBOT_ACTIONS.index("c")
    policy = _policy_of_table(start)
    _, policy, steps = policy_iteration(perturbed, policy, tol, max_iterations)
    iteration = steps + 1  # policy evaluations until it settled
    # Polish on the unperturbed costs: the tie-break may have kept a policy that is worse by
    # less than tie_break * (expected iterations); improve while a *proper* policy does better.
    values, policy, _ = policy_iteration(primary, policy, tol, max_iterations, accept=lambda p: _proper(primary, p))
    q = q_values(primary, values)
    gap = (q.max(axis=0) - values)[live]
    residual = float(np.max(gap / np.maximum(1.0, np.abs(values[live])))) if live.any() else 0.0
    limit = max(10 * tol, 1e-6)
    if residual > limit:
        raise InvalidGameError(f"the optimal policy's Bellman residual {residual:.3g} exceeds {limit:g}")
    return OptimalPolicy(structure, model, _table_of_policy(policy, cubes), -values, max(residual, 0.0), iteration)


def _proper(mdp: TabularMDP, policy: np.ndarray) -> bool:
    """True if, under ``policy``, every state can reach a terminal state (so, the chain being
    finite, reaches one with probability 1)."""
    states = np.arange(mdp.terminal.size)
    reach = mdp.transitions[policy, states, :] > 0
    ok = mdp.terminal.copy()
    while True:
        new = ok | (reach & ok[None, :]).any(axis=1)
        if np.array_equal(new, ok):
            return bool(ok.all())
        ok = new


def case_table(case: str, durations: Durations, model: HumanModel, cubes: int) -> np.ndarray:
    """The reaction table of the paper's case (C1, C2, C3) as ``table[placed, wrong, h]``: the
    framework's own decision, through :func:`hrcopt.sim.policy.case_policy`."""
    return np.asarray(case_policy(case, cubes, durations, model).table, dtype=np.int64)


def reachable_states(structure: AssemblyStructure, model: HumanModel, table: np.ndarray) -> np.ndarray:
    """``mask[s]``: the states a game under ``table`` visits with positive probability."""
    seen = np.zeros(structure.n_states, dtype=bool)
    seen[0] = True
    p = model.as_array()
    frontier = [0]
    while frontier:
        s = frontier.pop()
        if s == structure.terminal_state:
            continue
        for h in range(3):
            if p[h] > 0:
                nxt = int(structure.next_state[s, h, int(table[s // 2, s % 2, h])])
                if not seen[nxt]:
                    seen[nxt] = True
                    frontier.append(nxt)
    return seen


def reachable_decisions(structure: AssemblyStructure, model: HumanModel, table: np.ndarray) -> np.ndarray:
    """``mask[placed, wrong, h]``: the decision points a game under ``table`` reaches with
    positive probability from the empty board (the robot acts there)."""
    p = model.as_array()
    seen = np.zeros(structure.n_states, dtype=bool)
    frontier = [0]
    seen[0] = True
    mask = np.zeros((structure.cubes, 2, 3), dtype=bool)
    while frontier:
        s = frontier.pop()
        if s == structure.terminal_state:
            continue
        placed, wrong = s // 2, s % 2
        for h in range(3):
            if p[h] <= 0:
                continue
            if structure.robot_acts[s, h]:
                mask[placed, wrong, h] = True
            nxt = int(structure.next_state[s, h, int(table[placed, wrong, h])])
            if not seen[nxt]:
                seen[nxt] = True
                frontier.append(nxt)
    return mask


def same_decisions(structure: AssemblyStructure, model: HumanModel, first: np.ndarray, second: np.ndarray) -> bool:
    """True when two reaction tables choose the same action at every decision point that the
    first reaches: then they play the same games."""
    mask = reachable_decisions(structure, model, first)
    return bool(np.all(np.asarray(first)[mask] == np.asarray(second)[mask]))


__all__ = [
    "ADDITIVE_METRICS", "AssemblyStructure", "CORRECTIONS", "Objective", "OptimalPolicy", "REACTIONS", "TIME", "case_table",
    "evaluate_table", "pass_durations", "reachable_decisions", "reachable_states", "same_decisions", "solve",
    "table_from_reactions", "COMPARED", "Comparison", "Headline", "HUMAN_ERRORS", "PAPER_CUBES", "PAPER_RATIOS",
    "compare_config", "compare_grid", "headline", "human_error_reduction_vs_c1",
]


# ---------------------------------------------------------------------------------------------
# C1, C2, C3 and the optimum side by side, exactly.

PAPER_CUBES = (2, 3, 4, 5)
PAPER_RATIOS = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
HUMAN_ERRORS = Objective({"number_of_human_errors": 1.0})
COMPARED = ("C1", "C2", "C3", "optimal")


def human_error_reduction_vs_c1(c1_errors: float, errors: float) -> float:
    """The unbiased error metric next to Eq. 17: the reduction (%) of the expected number of
    human errors per task against C1, ``(E_C1[N_he] - E[N_he]) / E_C1[N_he] * 100``; 0 when C1
    expects none (I3 = 0). By Wald's identity E[N_he] = I3 * E[N_ha] under any policy: a robot
    reduces errors only by giving the human fewer turns."""
    return 0.0 if c1_errors <= 0 else (c1_errors - errors) / c1_errors * 100.0


@dataclass(frozen=True)
class Comparison:
    """One point of the grid: exact expected time (s), its std, expected human errors per task
    and Eq. 17's measured error ratio, for C1, C2, C3 and the optimum."""

    cubes: int
    ratio: float
    human_pass_time: float
    i1: float
    i2: float
    correction: str
    time: dict[str, float]
    std: dict[str, float]
    errors: dict[str, float]
    error_ratio: dict[str, float]
    c3_choice: str
    optimal_is_c3: bool
    state_dependent: bool
    policy: ReactionPolicy

    @property
    def i3(self) -> float:
        return max(0.0, 1.0 - (self.i1 + self.i2))

    @property
    def gap(self) -> float:
        """How much slower C3 is than the optimum, in % of C3's expected time."""
        return (self.time["C3"] - self.time["optimal"]) / self.time["C3"] * 100.0

    @property
    def gap_seconds(self) -> float:
        return self.time["C3"] - self.time["optimal"]

    def eq17(self, case: str) -> float:
        """Eq. 17 (percent) for ``case``'s games: (I3 - mean(N_he/N_ha)) / I3 * 100."""
        from hrcopt.sim.result import human_error_reduction

        return human_error_reduction(self.i3, self.error_ratio[case])

    def row(self) -> dict[str, float | int | str | bool]:
        out: dict[str, float | int | str | bool] = {
            "cubes": self.cubes, "ratio": self.ratio, "human_pass_time": self.human_pass_time, "I1": self.i1,
            "I2": self.i2, "I3": round(self.i3, 10), "correction": self.correction, "c3_choice": self.c3_choice,
        }
        for case in COMPARED:
            out[f"time_{case}"] = self.time[case]
        for case in COMPARED:
            out[f"std_{case}"] = self.std[case]
        out["gap_C3_optimal_pct"] = self.gap
        out["gap_C3_optimal_s"] = self.gap_seconds
        out["time_improvement_C3_pct"] = (self.time["C1"] - self.time["C3"]) / self.time["C1"] * 100.0
        out["time_improvement_optimal_pct"] = (self.time["C1"] - self.time["optimal"]) / self.time["C1"] * 100.0
        for case in COMPARED:
            out[f"errors_{case}"] = self.errors[case]
        for case in ("C3", "optimal"):
            out[f"error_reduction_{case}_pct"] = human_error_reduction_vs_c1(self.errors["C1"], self.errors[case])
        for case in ("C1", "C3", "optimal"):
            out[f"eq17_{case}_pct"] = self.eq17(case)
        out["optimal_is_c3"] = self.optimal_is_c3
        out["state_dependent"] = self.state_dependent
        return out


def _state_dependent(structure: AssemblyStructure, model: HumanModel, table: np.ndarray) -> bool:
    mask = reachable_decisions(structure, model, table)
    for h in range(3):
        chosen = table[:, :, h][mask[:, :, h]]
        if chosen.size and np.any(chosen != chosen[0]):
            return True
    return False


def compare_config(cubes: int, ratio: float, human_pass_time: float = 0.0, models: Sequence[HumanModel] | None = None,
                   correction: str = "immediate", objective: Objective = TIME, error_ratio: bool = True) -> list[Comparison]:
    """C1, C2, C3 and the optimum (for ``objective``, time by default) on every human model of
    one configuration (the paper's 65 by default): times by the exact evaluator
    (:func:`hrcopt.sim.exact.exact_batch`), expected errors by the linear system, Eq. 17's
    error ratio by the exact evaluator's truncated sum (skipped with ``error_ratio=False``)."""
    from hrcopt.humans import paper_grid
    from hrcopt.sim.exact import exact_batch

    cubes = _check_cubes(cubes)
    models = list(paper_grid() if models is None else models)
    if not models:
        raise InvalidGameError("compare_config needs at least one human model, got none")
    durations = pass_durations(Durations.from_ratio(ratio), human_pass_time)
    structure = AssemblyStructure(cubes, durations, objective, correction)
    counting = AssemblyStructure(cubes, durations, HUMAN_ERRORS, correction)
    solutions = [solve(cubes, durations, m, objective, structure=structure, correction=correction) for m in models]
    policies = {
        "C1": [case_policy("C1", cubes, durations) for _ in models],
        "C2": [case_policy("C2", cubes, durations) for _ in models],
        "C3": [case_policy("C3", cubes, durations, m) for m in models],
        "optimal": [s.policy for s in solutions],
    }
    n = len(models)
    c = [cubes] * n
    d = [durations] * n
    tol = 1e-12 if error_ratio else 1.0
    first = exact_batch(c, d, models, policies["C3"], policies["C1"], tol=tol)
    second = exact_batch(c, d, models, policies["optimal"], policies["C2"], tol=tol)
    third = exact_batch(c, d, models, policies["C1"], policies["C2"], tol=tol) if error_ratio else second
    out = []
    for i, m in enumerate(models):
        time = {"C1": first[i].c1_mean, "C2": second[i].c1_mean, "C3": first[i].c3_mean, "optimal": second[i].c3_mean}
        std = {"C1": first[i].c1_std, "C2": second[i].c1_std, "C3": first[i].c3_std, "optimal": second[i].c3_std}
        errors = {k: evaluate_table(counting, m, policies[k][i].table) for k in COMPARED}
        nan = float("nan")
        ratios = ({"C1": third[i].error_ratio, "C3": first[i].error_ratio, "optimal": second[i].error_ratio}
                  if error_ratio else {"C1": nan, "C3": nan, "optimal": nan})
        c3_reactions = policies["C3"][i].reactions
        choice = "C2" if c3_reactions == policies["C2"][i].reactions and c3_reactions != policies["C1"][i].reactions else "C1"
        table = solutions[i].table
        out.append(Comparison(
            cubes, float(ratio), float(human_pass_time), m.i1, m.i2, correction, time, std, errors, ratios, choice,
            same_decisions(structure, m, np.asarray(policies["C3"][i].table, dtype=np.int64), table)
            and same_decisions(structure, m, table, np.asarray(policies["C3"][i].table, dtype=np.int64)),
            _state_dependent(structure, m, table), solutions[i].policy,
        ))
    return out


def compare_grid(cubes: Sequence[int] = PAPER_CUBES, ratios: Sequence[float] = PAPER_RATIOS,
                 pass_times: Sequence[float] = (0.0, 15.0), correction: str = "immediate", objective: Objective = TIME,
                 error_ratio: bool = True) -> list[Comparison]:
    """:func:`compare_config` over the paper's grid (Sec. 5.4.3: 2-5 cubes, ratios 1-5, 65
    humans) for each human pass time."""
    if not cubes or not ratios or not pass_times:
        raise InvalidGameError("the grid needs at least one cube count, one ratio and one pass time")
    return [row for t in pass_times for n in cubes for k in ratios
            for row in compare_config(n, k, t, None, correction, objective, error_ratio)]


@dataclass(frozen=True)
class Headline:
    """Largest and mean gap (%) of C3 to the optimum over a set of comparisons, and where the
    largest one is."""

    human_pass_time: float
    correction: str
    points: int
    largest_gap: float
    mean_gap: float
    improved_points: int
    worst: Comparison


def headline(comparisons: Sequence[Comparison]) -> list[Headline]:
    """One :class:`Headline` per (human pass time, correction rule)."""
    groups: dict[tuple[float, str], list[Comparison]] = {}
    for c in comparisons:
        groups.setdefault((c.human_pass_time, c.correction), []).append(c)
    out = []
    for (t, corr), rows in sorted(groups.items(), key=lambda kv: (CORRECTIONS.index(kv[0][1]), kv[0][0])):
        gaps = np.array([r.gap for r in rows])
        worst = rows[int(np.argmax(gaps))]
        out.append(Headline(t, corr, len(rows), float(gaps.max()), float(gaps.mean()), int((gaps > 1e-9).sum()), worst))
    return out
