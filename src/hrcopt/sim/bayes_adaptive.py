"""The Bayes-adaptive robot: it plans on its belief about the human, not on the belief's mean.

The robot does not know its human's probabilities theta; it knows the population they come
from, Dirichlet(alpha) (:class:`~hrcopt.humans.bayesian.DirichletHuman`, e.g. the prior a
study's fit gives, :meth:`~hrcopt.humans.population.PopulationModel.prior`). After seeing n
actions (the counts n) its belief is Dirichlet(alpha + n), and the next action of the human
is a with probability (alpha_a + n_a) / (A + |n|): the human drawn from the population is a
Polya urn. So the robot's problem is a Markov decision process over (task state, counts): the
*Bayes-adaptive* process. Its optimal policy minimises the expected cost over the humans of
the population, and no other robot (the posterior-mean robot of :mod:`hrcopt.sim.adaptive`
among them) does better there; it also values information, e.g. a robot that waits to see
what the human does when that is worth more than the time it costs.

The counts grow without bound (a human may pass or err forever), so the robot learns for the
first H actions of the human (the *horizon*) and then stops: it keeps the posterior-mean
robot's plan for its estimate then (both robots do, so that they are compared on the same
footing). Every iteration in which the task goes on has one action of the learned human (a
sequential iteration has every agent's, a simultaneous one too), so |n| grows by one per
iteration and the belief states form H layers, solved by backward induction from layer H:

* **The continuation after H, priced**: after the H-th action the human's probabilities are
  still uncertain, Dirichlet(alpha + n), and the expected cost to go of the fixed plan pi is
  E[V^pi_theta(s)] over that Dirichlet (de Finetti). It is computed by a product Gauss-Jacobi
  rule over stick-breaking coordinates (:func:`dirichlet_quadrature`, exact for a value that
  grows like 1 / theta_a, the plan that waits for the human's a), and the robot is solved on
  it: its policy minimises, and ``value`` reports, its true expected cost on the population
  it is built for (ties in the induction are then ties in the true value).
* **A rigorous bracket** of that expectation: below, the cheapest path to completion L(s);
  above, a drift bound: with Phi the plan's value at the estimate, every learned action a
  either leaves Phi's expectation alone or lowers it by Delta_{s,a} > 0, so V^pi_theta(s) <=
  Phi(s) max_s' c_s' / (sum_a theta_a Delta_{s',a}) (Phi M is a supersolution of the plan's
  Bellman equation), and 1 / (sum_{a in S} theta_a) has the closed-form Dirichlet expectation
  (B - 1) / (beta_S - 1). Putting L and U at layer H brackets the robot's true expected cost:
  [low, high] (infinite when the bound does not exist: a plan under which a human action can
  make things worse, or a population whose humans may make no progress for so long that the
  expected time is itself infinite). The bracket shrinks as H grows.
* **The truncated model P_H** (``truncated``): the same layers with the human after H playing
  the estimate's probabilities. It underprices an uncertain human (with 0 s waits a robot
  reaches layer H cheaply), so it is reported beside the true value, never as the robot's.

Against one human with known theta (a human drawn from the population), the same layers are
played with theta instead of the urn, and the robot's plan after layer H is evaluated exactly
(a linear system per plan): the values are then exact.

The layers depend on the prior only through alpha + n: priors whose parameters lie whole
actions apart with the same total (the populations of the grid of Sec. 5.4.3) meet at the same
beliefs with the same number of actions left, so their robots are solved in one set of layers,
each from its own root (:func:`values_of_populations`).

Where the human cannot play every action (the real puzzle's last empty slot, where the one
free cube can only go to its own slot: g or w), their choice is theta restricted to the legal
set R and renormalised, theta_a / theta_R, as everywhere in the library. Under Dirichlet(beta)
the share theta_R is independent of the choice within R, which is Dirichlet(beta_R)
(aggregation): there the urn's next action is a with probability (beta_a + n_a) / (beta_R +
n_R), and on the last slot the layers are a Beta-Bernoulli stopping problem on the g-vs-w
choice, Beta(beta_g + n_g, beta_w + n_w). This is exact while no iteration leads from a
restricted turn back to a free one (after one, the belief is no longer one Dirichlet): the
robot's actions that would are dominated in the puzzle (removing a placed cube when placing the
last one completes the task) and are left out; a task where they are not is refused
(:meth:`BayesAdaptiveRobot._restrictions`).

Any finite task works (:func:`~hrcopt.methods.tabular.tabulate`) with one human and an
objective that is a weighted sum of additive metrics with weights >= 0.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from hrcopt.core.memo import register_cache
from hrcopt.errors import InvalidGameError
from hrcopt.humans.bayesian import DirichletHuman, rounded_key
from hrcopt.methods.tabular import CHANCE, DECISION, LEAF, TaskTable
from hrcopt.sim.adaptive import AdaptiveRobot
from hrcopt.sim.bayes_kernels import backward_layers, expected_plan_values, plan_values
from hrcopt.sim.optimal import objective_weights

__all__ = ["DEFAULT_HORIZON", "BayesAdaptiveRobot", "PolicyValue", "count_layers", "dirichlet_quadrature", "play_bayes_game",
           "stick_rules", "values_of_populations"]

DEFAULT_HORIZON = 60
#: the largest number of belief states (count vectors x task states) solved at once
MAX_BELIEF_STATES = 20_000_000
TIE_BREAK = 1e-9


# -- count vectors --------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4096)
def _compositions(total: int, parts: int) -> np.ndarray:
    """Every vector of ``parts`` integers >= 0 summing to ``total`` (lexicographic, first
    entry decreasing); read-only, shared."""
    if parts == 1:
        out = np.array([[total]], dtype=np.int64)
    else:
        firsts = np.arange(total, -1, -1, dtype=np.int64)
        rests = [_compositions(total - first, parts - 1) for first in range(total, -1, -1)]
        out = np.column_stack([np.repeat(firsts, [len(rest) for rest in rests]), np.concatenate(rests)])
    out.flags.writeable = False
    return out


register_cache(_compositions.cache_clear)


@dataclass(frozen=True)
class CountLayers:
    """The count vectors of K actions by their total N = 0..H: ``vectors[N]`` [V_N, K];
    ``up[N][a]`` the index in layer N + 1 of each vector of layer N plus one action a."""

    K: int
    H: int
    vectors: tuple[np.ndarray, ...]
    up: tuple[np.ndarray, ...]

    @property
    def size(self) -> int:
        return sum(v.shape[0] for v in self.vectors)

    def index(self, counts: Sequence[int]) -> tuple[int, int]:
        """(layer, position) of a count vector."""
        c = np.asarray(counts, dtype=np.int64)
        N = int(c.sum())
        if N > self.H or c.size != self.K:
            raise InvalidGameError(f"counts {tuple(counts)} are outside the belief layers (K={self.K}, H={self.H})")
        base = self.H + 1
        keys = self.vectors[N] @ (base ** np.arange(self.K))
        pos = int(np.flatnonzero(keys == int(c @ (base ** np.arange(self.K))))[0])
        return N, pos


def _horizon(H: Any) -> int:
    if isinstance(H, bool) or not isinstance(H, (int, np.integer)) or H < 1:
        raise InvalidGameError(f"the horizon H (human actions the robot learns from) must be an integer >= 1, got {H!r}")
    return int(H)


def count_layers(K: int, H: int) -> CountLayers:
    """:class:`CountLayers` for K actions up to a total of H (read-only, shared)."""
    return _count_layers(int(K), _horizon(H))


@functools.lru_cache(maxsize=64)
def _count_layers(K: int, H: int) -> CountLayers:
    base = H + 1
    weights = base ** np.arange(K, dtype=np.int64)
    vectors = tuple(_compositions(N, K) for N in range(H + 1))
    up = []
    for N in range(H):
        keys = vectors[N + 1] @ weights
        order = np.argsort(keys)
        shifted = vectors[N] @ weights
        up.append(np.stack([order[np.searchsorted(keys[order], shifted + weights[a])] for a in range(K)]))
    for u in up:
        u.flags.writeable = False
    return CountLayers(K, int(H), vectors, tuple(up))


register_cache(_count_layers.cache_clear)


# -- results ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PolicyValue:
    """A robot's expected cost over the population it is built for: ``value`` the true one
    (the uncertainty left after H human actions priced by quadrature), the rigorous bracket
    [``low``, ``high``] that holds it, and ``truncated`` its value on the truncated model P_H
    (which prices a human after H at the posterior mean: not the robot's value)."""

    name: str
    value: float
    low: float
    high: float
    truncated: float = math.nan

    @property
    def bound(self) -> float:
        """The bracket's width: how far the truncation may be from the truth."""
        return self.high - self.low

    def row(self) -> dict[str, float | str]:
        return {"robot": self.name, "expected_cost": self.value, "low": self.low, "high": self.high,
                "truncated": self.truncated}


# -- the robot -----------------------------------------------------------------------------------------
@dataclass(eq=False)
class BayesAdaptiveRobot:
    """The Bayes-adaptive robot of ``task`` for a human drawn from ``prior`` (Dirichlet, over
    the learned human's actions), planning on its belief for ``horizon`` human actions, then
    keeping the posterior-mean robot's plan (``continuation``: the posterior-mean
    :class:`~hrcopt.sim.adaptive.AdaptiveRobot` with the same prior, planner "optimal" and
    ``resolution``). ``objective``: what it minimises (time to completion by default)."""

    task: Any
    prior: DirichletHuman | None = None
    horizon: int = DEFAULT_HORIZON
    objective: Any = None
    human: str | None = None
    resolution: float = 0.01
    continuation: AdaptiveRobot | None = None
    table: TaskTable | None = None
    _solved: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.continuation is None:
            self.continuation = AdaptiveRobot(self.task, "optimal", self.prior, self.resolution, self.objective, self.human)
        elif not isinstance(self.continuation, AdaptiveRobot):
            raise InvalidGameError(f"continuation must be an AdaptiveRobot, got {type(self.continuation).__name__}")
        pm = self.continuation
        self.human = pm.human
        self.prior = pm.prior
        if self.table is None:
            self.table = pm.table
        self.weights = objective_weights(self.objective, self.task)
        negative = [m for m, eps in self.weights.items() if eps < 0]
        if negative:
            raise InvalidGameError(f"the Bayes-adaptive robot needs weights >= 0, got {negative[0]}={self.weights[negative[0]]}")
        self.layers = count_layers(len(self.prior.actions), self.horizon)  # type: ignore[union-attr]
        states = self.layers.size * self.table.n_states
        if states > MAX_BELIEF_STATES:
            raise InvalidGameError(f"{self.layers.size} count vectors x {self.table.n_states} task states = {states} belief states "
                                   f"exceed {MAX_BELIEF_STATES}: choose a smaller horizon (now {self.horizon})")
        self._structure()

    # -- the table, seen from the learned human ------------------------------------------------------
    def _structure(self) -> None:
        t = self.table
        agents = [a.name for a in t.task.agents]
        learned = agents.index(self.human)
        actions = self.prior.actions  # type: ignore[union-attr]
        cost = t.cost(self.weights)
        if np.any(cost < -1e-12):
            raise InvalidGameError("the objective has negative iteration costs; the Bayes-adaptive robot needs costs >= 0")
        self.cost = np.maximum(cost, 0.0)
        chance = t.kind == CHANCE
        self.learned = np.flatnonzero(chance & (t.agent == learned))
        slot_action = np.full(t.children.shape, -1, dtype=np.int64)
        for n in self.learned:
            legal = t.legal[n]
            unknown = [a for a in legal if a not in actions]
            if unknown:
                raise InvalidGameError(f"the learned human {self.human!r} plays {unknown[0]!r}, which the prior "
                                       f"({', '.join(actions)}) does not have")
            slot_action[n, : len(legal)] = [actions.index(a) for a in legal]
        self.slot_action = slot_action
        others = sorted({agents[int(t.agent[n])] for n in np.flatnonzero(chance & (t.agent != learned))})
        if others:
            raise InvalidGameError(f"the Bayes-adaptive robot learns one human; the task also has {', '.join(others)}")
        self.fixed = np.zeros(t.children.shape)
        # the learned action on the path to each node (-1: not yet)
        delta = np.full(t.n_nodes, -1, dtype=np.int64)
        learned_nodes = set(self.learned.tolist())
        for n in np.argsort(t.depth, kind="stable"):
            for k, c in enumerate(t.children[n]):
                if c >= 0:
                    delta[c] = slot_action[n, k] if n in learned_nodes else delta[n]
        self.delta = delta
        leaves = t.leaves
        bad = leaves[(delta[leaves] < 0) & (t.next_state[leaves] != t.done)]
        if bad.size:
            raise InvalidGameError("an iteration goes on without an action of the learned human: the counts would not grow "
                                   "by one per iteration (not supported)")
        self._restrictions()

    def _restrictions(self) -> None:
        """The states where the learned human cannot play every action (the last empty slot of
        the real puzzle, :class:`~hrcopt.tasks.assembly.AssemblyTask` without
        ``last_slot_errors``): ``legal_mask`` [S, K]. There the human's choice among the legal
        set R is theta restricted to R and renormalised; under Dirichlet(beta) the share
        theta_R splits off independently of the choice within R (aggregation), which is
        Dirichlet(beta_R): the posterior after restricted turns is no longer Dirichlet(beta + n)
        in general, but for every value read from R's actions alone it is, with n the counts of
        every turn. So the layers stay exact as long as no iteration leads from a restricted
        state to an unrestricted one: the robot's actions that would are refused (``allowed``
        False) when another action completes the task for no more than they cost at the least
        (their iteration plus the cheapest completion), which no belief can change; a task
        where one is not dominated so is refused. All restricted states must share one R."""
        t = self.table
        K = len(self.prior.actions)  # type: ignore[union-attr]
        S = t.n_states
        mask = np.ones((S, K), dtype=bool)
        seen = np.zeros(S, dtype=bool)
        for n in self.learned:
            s = int(t.node_state[n])
            row = np.zeros(K, dtype=bool)
            row[self.slot_action[n][self.slot_action[n] >= 0]] = True
            if seen[s] and not np.array_equal(mask[s], row):
                raise InvalidGameError(f"the learned human {self.human!r} has different legal actions at two of its turns in "
                                       f"{t.states[s]!r} (not supported)")
            mask[s], seen[s] = row, True
        self.legal_mask = mask
        restricted = ~mask.all(axis=1)
        self.allowed = t.children >= 0
        if not restricted.any():
            return
        subsets = {tuple(r) for r in mask[restricted]}
        if len(subsets) > 1:
            raise InvalidGameError(f"the learned human {self.human!r} has more than one restricted set of legal actions "
                                   "(the belief is then no longer one Dirichlet: not supported)")
        cheapest = np.append(self._cheapest(None), 0.0)
        leaves = t.leaves
        ends = np.full(t.n_nodes, -1, dtype=np.int64)  # per leaf: -1 completes, 0 restricted, 1 unrestricted next state
        ends[leaves] = np.where(t.next_state[leaves] == t.done, -1, (~restricted[np.minimum(t.next_state[leaves], S - 1)]).astype(np.int64))
        low = np.zeros(t.n_nodes)  # the least cost from a node to completion, whatever happens
        worst = np.zeros(t.n_nodes)  # the most an iteration from a node costs when it surely completes (inf otherwise)
        returns = np.zeros(t.n_nodes, dtype=bool)
        low[leaves] = self.cost[leaves] + cheapest[t.next_state[leaves]]
        worst[leaves] = np.where(ends[leaves] < 0, self.cost[leaves], np.inf)
        returns[leaves] = ends[leaves] > 0
        positive = self.fixed > 0
        positive[self.learned] = self.slot_action[self.learned] >= 0
        for d in range(t.max_depth - 1, -1, -1):
            for n in np.flatnonzero((t.depth == d) & (t.kind != LEAF)):
                if not restricted[int(t.node_state[n])]:
                    continue
                ch = t.children[n]
                kids = [int(c) for k, c in enumerate(ch) if c >= 0 and (t.kind[n] == DECISION or positive[n, k])]
                if t.kind[n] == DECISION:
                    safe = [c for c in kids if not returns[c]]
                    bound = min((worst[c] for c in safe), default=np.inf)
                    for k, c in enumerate(ch):
                        if c >= 0 and returns[c]:
                            if not bound <= low[c] * (1 + 1e-12):
                                raise InvalidGameError(
                                    f"in {t.states[int(t.node_state[n])]!r} the robot's {t.legal[n][k]!r} leads the learned human "
                                    "from a restricted turn back to a free one, which no other action rules out: the belief "
                                    "is then no longer one Dirichlet (not supported)")
                            self.allowed[n, k] = False
                    kids = [c for k, c in enumerate(ch) if c >= 0 and self.allowed[n, k]]
                    low[n] = min(low[c] for c in kids)
                    worst[n] = min(worst[c] for c in kids)
                else:
                    low[n] = min(low[c] for c in kids)
                    worst[n] = max(worst[c] for c in kids)
                returns[n] = any(returns[c] for c in kids)
        back = [s for s in np.flatnonzero(restricted) if returns[t.root[s]]]
        if back:
            raise InvalidGameError(f"from {t.states[int(back[0])]!r} the learned human's restricted turn can lead back to a free "
                                   "one: the belief is then no longer one Dirichlet (not supported)")

    # -- the posterior-mean robot's plans ------------------------------------------------------------
    def _plans(self, counts: np.ndarray) -> np.ndarray:
        """The posterior-mean robot's plan (slots per node) for each row of counts [V, K]: its
        plan for the rounded estimate (:meth:`AdaptiveRobot.policy_for_key`), looked up in a
        table over the rounding grid shared by every robot with the same continuation."""
        index = self._plan_index(counts)
        if not index.size:
            return np.zeros((0, self.table.n_nodes), dtype=np.int64)
        return self.continuation._cache["bayes-plan-array"][index]  # type: ignore[union-attr]

    def _plan_index(self, counts: np.ndarray) -> np.ndarray:
        """For each row of counts [V, K], the index of its plan (:meth:`_plans`) in the shared
        table's ``bayes-plan-array``."""
        pm = self.continuation
        alpha = np.asarray(self.prior.alpha)  # type: ignore[union-attr]
        post = counts + alpha
        keys = rounded_key(post / post.sum(axis=1, keepdims=True), pm.resolution)  # type: ignore[union-attr]
        cache = pm._cache  # type: ignore[union-attr]
        steps = int(round(1.0 / pm.resolution))  # type: ignore[union-attr]
        shape = (steps + 1,) * keys.shape[1]
        if "bayes-plan-index" not in cache:
            cache["bayes-plan-index"] = np.full(int(np.prod(shape)), -1, dtype=np.int64)
            cache["bayes-plans"], cache["bayes-plan-ids"] = [], {}
        index, plans, ids = cache["bayes-plan-index"], cache["bayes-plans"], cache["bayes-plan-ids"]
        code = np.ravel_multi_index(tuple(keys.T), shape)
        absent = index[code] < 0
        missing = np.unique(code[absent]) if absent.any() else code[:0]
        if missing.size:
            found = pm.policies_for_keys(np.stack(np.unravel_index(missing, shape), axis=1))  # type: ignore[union-attr]
            for k, plan in zip(missing, found):  # the distinct plans, each once
                key = np.asarray(plan).tobytes()
                if key not in ids:
                    ids[key] = len(plans)
                    plans.append(plan)
                index[k] = ids[key]
        if not len(plans):
            return code[:0]
        if cache.get("bayes-plan-array") is None or len(cache["bayes-plan-array"]) != len(plans):
            cache["bayes-plan-array"] = np.asarray(plans)
        seen = np.zeros(len(plans), dtype=bool)
        seen[index[code]] = True
        used = cache["bayes-plan-array"][seen]  # each distinct plan checked once
        refused = ~self.allowed[np.arange(self.table.n_nodes)[None, :], used] & (self.table.kind == DECISION)[None, :]
        if refused.any():
            n = int(np.flatnonzero(refused.any(axis=0))[0])
            raise InvalidGameError(f"the posterior-mean robot plays {self.table.legal[n][int(used[refused.any(axis=1)][0, n])]!r} in "
                                   f"{self.table.states[int(self.table.node_state[n])]!r}, which leads the learned human back from "
                                   "a restricted turn to a free one (not supported)")
        return index[code]

    def pm_slots(self, vec: np.ndarray) -> np.ndarray:
        """The posterior-mean robot's slot at every decision node for each count vector of
        ``vec`` [V, K]: [decisions, V] (its estimate includes the human's action of the iteration)."""
        t = self.table
        d = t.decisions
        out = np.zeros((d.size, vec.shape[0]), dtype=np.int64)
        for a in np.unique(self.delta[d]):
            rows = np.flatnonzero(self.delta[d] == a)
            counts = vec.copy()
            if a >= 0:
                counts[:, a] += 1
            index = self._plan_index(counts)
            out[rows] = self.continuation._cache["bayes-plan-array"][:, d[rows]][index].T  # type: ignore[union-attr]
        return out

    # -- conditional transitions of a fixed plan ------------------------------------------------------
    def _conditional(self, plan: np.ndarray, cost: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For a fixed plan: P[a, s, s'] (s' over states and, last, completion) and C[a, s], the
        transitions and expected costs of an iteration given the learned action a (the other
        humans' probabilities folded in), and (P0, C0) for the iterations where the learned
        human does not act (they complete the task)."""
        t = self.table
        K = len(self.prior.actions)  # type: ignore[union-attr]
        S = t.n_states
        P = np.zeros((K, S, S + 1))
        C = np.zeros((K, S))
        P0 = np.zeros((S, S + 1))
        C0 = np.zeros(S)
        leaves = t.leaves
        for a in range(K):
            w = self.fixed.copy()
            w[self.learned] = (self.slot_action[self.learned] == a).astype(float)
            r = t.reach(t.edge_weights(w, plan))
            mine = leaves[self.delta[leaves] == a]
            np.add.at(P[a], (t.node_state[mine], t.next_state[mine]), r[mine])
            np.add.at(C[a], t.node_state[mine], r[mine] * cost[mine])
            if a == 0:
                none = leaves[self.delta[leaves] < 0]
                np.add.at(P0, (t.node_state[none], t.next_state[none]), r[none])
                np.add.at(C0, t.node_state[none], r[none] * cost[none])
        return P, C, P0, C0

    def _plan_values(self, plan: np.ndarray, theta: np.ndarray, measure: str | None = None) -> np.ndarray:
        """V of a fixed plan against humans with probabilities ``theta`` [M, K]: [M, S] (the
        objective's cost, or the expected total of ``measure``)."""
        P, C, P0, C0 = self._conditional_cached(plan, measure)
        values = plan_values(P, C, P0, C0, self.legal_mask, np.ascontiguousarray(theta, dtype=np.float64))
        if not np.all(np.isfinite(values)):
            raise InvalidGameError("the posterior-mean plan never completes the task against one of these humans")
        return values

    def _cost(self, measure: str | None) -> np.ndarray:
        return self.cost if measure is None else self.table.measure(measure)

    def _conditional_cached(self, plan: np.ndarray, measure: str | None = None):  # noqa: ANN202
        cache = self._solved.setdefault("conditional", {})
        key = (plan.tobytes(), measure)
        if key not in cache:
            cache[key] = self._conditional(plan, self._cost(measure))
        return cache[key]

    # -- the frontier (layer H) -------------------------------------------------------------------------
    @cached_property
    def frontier(self) -> dict[str, np.ndarray]:
        """Per count vector v of layer H (and task state s): ``plan`` index, ``W`` the plan's
        value against a human with the estimate's probabilities (P_H), ``F`` its expected value
        over the Dirichlet(alpha + v) of the human's probabilities (the true continuation, by
        quadrature where :meth:`solve` prices it, ``priced``; ``L`` elsewhere), and ``L`` and ``U``
        the rigorous bounds of that expectation."""
        t = self.table
        S = t.n_states
        vec = self.layers.vectors[self.layers.H]
        alpha = np.asarray(self.prior.alpha)  # type: ignore[union-attr]
        post = vec + alpha
        index = self._plan_index(vec)
        used, plan_of = np.unique(index, return_inverse=True)
        uniq = self.continuation._cache["bayes-plan-array"][used]  # type: ignore[union-attr]
        plan_of = plan_of.ravel()
        mean = post / post.sum(axis=1, keepdims=True)
        W = np.zeros((S, vec.shape[0]))
        L = np.zeros((S, vec.shape[0]))
        U = np.zeros((S, vec.shape[0]))
        B = post.sum(axis=1)
        for u, plan in enumerate(uniq):
            cols = np.flatnonzero(plan_of == u)
            phi = self._plan_values(plan, mean[cols])  # [m, S]
            W[:, cols] = phi.T
            P, C, P0, C0 = self._conditional_cached(plan)
            nxt = np.concatenate([phi, np.zeros((cols.size, 1))], axis=1)  # Phi of the next state, 0 when complete
            expected = np.einsum("kst,mt->mks", P, nxt)  # E[Phi(s') | s, a] (with the learned human acting)
            delta = np.where(self.legal_mask.T[None], phi[:, None, :] - expected, 0.0)  # [m, K, S] (0: a not legal at s)
            U[:, cols] = _drift_bound(phi, delta, C, C0, post[cols], B[cols], upper=True).T
            L[:, cols] = np.maximum(self._cheapest(plan)[:, None], _drift_bound(phi, delta, C, C0, post[cols], B[cols], upper=False).T)
        return {"plans": uniq, "plan_ids": used, "plan_of": plan_of, "W": W, "L": L, "U": U, "F": L.copy(),
                "priced": np.zeros(vec.shape[0], dtype=bool), "post": post}

    def _pricing_order(self, root: np.ndarray) -> tuple[np.ndarray, int]:
        """Where to price the continuation first for the robot started at the counts ``root``
        (whose prior is this one's plus those counts, and whose horizon ends at layer H): the
        vectors of layer H it reaches (those above ``root``), the most likely first (the urn's
        probability of the counts, Dirichlet-multinomial) times the width of their bracket; and
        how many of them make all but ``FRONTIER_TOLERANCE`` of that score (at least one)."""
        f = self.frontier
        vec = self.layers.vectors[self.layers.H]
        cols = np.flatnonzero(np.all(vec >= root, axis=1))
        alpha = np.asarray(self.prior.alpha) + root  # type: ignore[union-attr]
        if "lgamma" not in f:  # log Gamma of the frontier's parameters, their totals and of n + 1: shared by every root
            f["lgamma"] = (_lgamma(f["post"]), _lgamma(f["post"].sum(axis=1)), _lgamma(np.arange(self.layers.H + 1) + 1.0))
        lg_post, lg_total, lg_factorial = f["lgamma"]
        counts = vec[cols] - root
        log_dm = (lg_factorial[counts.sum(axis=1)[0]] - lg_factorial[counts].sum(axis=1) + _lgamma(alpha.sum()) - lg_total[cols]
                  + (lg_post[cols] - _lgamma(alpha)).sum(axis=1))
        with np.errstate(invalid="ignore", over="ignore"):
            score = np.exp(log_dm) * (f["U"][:, cols] - f["L"][:, cols]).max(axis=0)
        score = np.where(np.isnan(score), np.inf, score)
        order = np.argsort(-score, kind="stable")
        rest = np.cumsum(score[order][::-1])[::-1]  # the score left from each position on
        first = int(np.searchsorted(-rest, -FRONTIER_TOLERANCE * max(1.0, float(np.max(f["L"][0, cols]))), side="right"))
        return cols[order], max(first, 1)

    def _price(self, f: dict, cols: np.ndarray) -> None:
        """The true continuation ``F`` at the vectors ``cols`` of layer H, by quadrature, inside
        the rigorous bracket (it can only leave it by its own error)."""
        cols = cols[~f["priced"][cols]]
        if not cols.size:
            return
        # E[V^pi_theta] over Dirichlet(beta) depends on beta and the plan alone: shared by every robot of
        # this continuation and objective (the populations of a grid configuration meet at the same beta)
        store = self.continuation._cache.setdefault(("bayes-continuation", self.cost.tobytes()), {})  # type: ignore[union-attr]
        keys = [(int(f["plan_ids"][u]), beta.tobytes()) for u, beta in zip(f["plan_of"][cols], np.round(f["post"][cols], 9))]
        todo = np.array([k not in store for k in keys], dtype=bool)
        fresh = cols[todo]
        for u in np.unique(f["plan_of"][fresh]):
            mine = np.flatnonzero(todo)[f["plan_of"][fresh] == u]
            values = self._expected_plan_values(f["plans"][u], f["post"][cols[mine]])
            store.update((keys[i], v) for i, v in zip(mine, values))
        values = np.stack([store[k] for k in keys], axis=1)
        f["F"][:, cols] = np.minimum(np.maximum(values, f["L"][:, cols]), f["U"][:, cols])
        f["priced"][cols] = True

    def _expected_plan_values(self, plan: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """E[V^plan_theta(s)] over theta ~ Dirichlet(beta[m]) for each row m: [m, S], by the
        product Gauss-Jacobi rule of :func:`dirichlet_quadrature` (``QUADRATURE_NODES`` per
        coordinate), its points made and valued in the compiled loop
        (:func:`~hrcopt.sim.bayes_kernels.expected_plan_values`) from the coordinates' rules
        (:func:`stick_rules`)."""
        P, C, P0, C0 = self._conditional_cached(plan)
        xs, ws = stick_rules(beta, QUADRATURE_NODES)
        values, finite = expected_plan_values(P, C, P0, C0, self.legal_mask, xs, ws)
        if not finite:
            raise InvalidGameError("the posterior-mean plan never completes the task against one of these humans")
        return values

    def _cheapest(self, plan: np.ndarray | None) -> np.ndarray:
        """The cheapest completion from each state under ``plan`` (None: the robot's cheapest
        choice too), over the outcomes with positive probability (a lower bound of every
        human's cost to go)."""
        t = self.table
        S = t.n_states
        best = np.zeros(S)
        positive = self.fixed > 0
        positive[self.learned] = self.slot_action[self.learned] >= 0
        for _ in range(S + 1):
            ext = np.append(best, 0.0)
            node = np.zeros(t.n_nodes)
            leaves = t.leaves
            node[leaves] = self.cost[leaves] + ext[t.next_state[leaves]]
            for d in range(t.max_depth - 1, -1, -1):
                at = np.flatnonzero((t.depth == d) & (t.kind != LEAF))
                ch = t.children[at]
                vals = np.where(ch >= 0, node[np.maximum(ch, 0)], np.inf)
                chance = np.where(positive[at], vals, np.inf).min(axis=1)
                chosen = vals.min(axis=1) if plan is None else vals[np.arange(at.size), np.maximum(plan[at], 0)]
                node[at] = np.where(t.kind[at] == DECISION, chosen, chance)
            new = node[t.root]
            if np.allclose(new, best, rtol=0, atol=0):
                break
            best = new
        return best

    # -- the layers ------------------------------------------------------------------------------------
    @cached_property
    def _flat(self) -> dict[str, np.ndarray]:
        """The layers and the table as flat arrays for the compiled backward pass."""
        t = self.table
        sizes = np.array([v.shape[0] for v in self.layers.vectors], dtype=np.int64)
        offset = np.concatenate([[0], np.cumsum(sizes)])
        up = np.concatenate([u for u in self.layers.up], axis=1) if self.layers.H else np.zeros((len(self.prior.actions), 0), np.int64)
        row = np.full(t.n_nodes, -1, dtype=np.int64)
        row[t.decisions] = np.arange(t.decisions.size)
        next_state = np.where(t.kind == LEAF, t.next_state, -1).astype(np.int64)
        return {"sizes": sizes, "offset": offset, "vectors": np.concatenate(self.layers.vectors).astype(np.float64),
                "up": np.ascontiguousarray(up, dtype=np.int64), "row": row, "next_state": next_state,
                "kind": t.kind.astype(np.int64), "children": t.children.astype(np.int64),
                "slot_action": self.slot_action.astype(np.int64), "delta": self.delta.astype(np.int64),
                "root": t.root.astype(np.int64)}

    def _run(self, frontier: np.ndarray, theta: np.ndarray | None, slots: np.ndarray | None, tie_break: float = 0.0,
             measure: str | None = None, stop: int = 0) -> tuple[np.ndarray, np.ndarray | None]:
        """Backward induction from layer H (``frontier`` [S, V_H, M]) to the root, the learned
        human being the urn (``theta`` None) or the humans ``theta`` [M, K]; the robot plays
        ``slots`` [decisions, all count vectors] or, when None, the best slot of column 0 with
        ``tie_break`` added to every iteration's cost there (the other columns, without it, follow
        that choice), returned. Returns the values of the first task state at the count vectors of
        layer ``stop`` [V_stop, M] (layer 0: the root's, [1, M]) and the choice."""
        f = self._flat
        t = self.table
        M = frontier.shape[2]
        choose = slots is None
        if choose:
            slots = np.zeros((t.decisions.size, int(f["offset"][-1])), dtype=np.int64)
        cost = self._cost(measure)
        alpha = np.asarray(self.prior.alpha, dtype=np.float64)  # type: ignore[union-attr]
        th = np.zeros((M, alpha.size)) if theta is None else np.ascontiguousarray(theta, dtype=np.float64)
        root = backward_layers(np.ascontiguousarray(frontier, dtype=np.float64), f["sizes"], f["offset"], f["vectors"], f["up"], f["kind"],
                         f["children"], f["slot_action"], f["delta"], f["next_state"], f["root"], f["row"], cost.astype(np.float64),
                         alpha, th, theta is None, slots, choose, int(t.done), self.allowed, float(tie_break), int(stop))
        return root, (slots if choose else None)

    # -- solving and evaluating ---------------------------------------------------------------------------
    def solve(self) -> BayesAdaptiveRobot:
        """Backward induction over the layers from the true continuation ``F`` at layer H (the
        plan with a tie-break of 1e-9 per iteration, so that among equal plans the shorter game
        wins); the policy is kept for every count vector.

        The quadrature is the costly part, and most count vectors of layer H are almost never
        reached (the task is over long before): ``F`` is priced first where the urn's probability
        of the counts times the bracket's width is largest, and held at its lower bound L
        elsewhere. Every value being monotone in the frontier, the robot solved on that is within
        e of the optimum and its value within e of the true one, e the expected bracket width
        left unpriced under its policy (the same for the posterior-mean robot's); more vectors
        are priced (twice as many each round) until e <= ``SOLVE_TOLERANCE`` of the value."""
        if "population" not in self._solved:
            self._solved["population"] = self._solve_roots(np.zeros((1, len(self.prior.actions)), dtype=np.int64))[0]  # type: ignore[union-attr]
        return self

    def _solve_roots(self, roots: np.ndarray) -> list[tuple[PolicyValue, PolicyValue]]:
        """:meth:`solve` for the robots started at the count vectors ``roots`` [R, K] of one layer
        kappa (the robots of the populations Dirichlet(prior + root), each learning for H - kappa
        actions: their layers are these layers from kappa on): one backward induction for all of
        them, the continuation priced where any of them needs it (each by its own order, as if
        alone, until each one's unpriced error is within the tolerance). Their values, in order."""
        f = self.frontier
        kappa = int(roots[0].sum())
        positions = np.array([self.layers.index(r)[1] for r in roots])
        pricing = [self._pricing_order(r) for r in roots]
        self._price(f, np.unique(np.concatenate([order[:first] for order, first in pricing])))
        while True:
            slack = np.where(f["priced"][None, :], 0.0, f["U"] - f["L"])
            # the choice on F with the tie-break; each policy on F, F + slack, and (for
            # population_values, the last round's) L, U and W
            values = [f["F"], f["F"] + slack, f["L"], f["U"], f["W"]]
            mine, chosen = self._run(np.stack([f["F"], *values], axis=2), None, None, TIE_BREAK, stop=kappa)
            mine = mine[positions, 1:]
            pm = self._run(np.stack(values, axis=2), None, self.pm_policy, stop=kappa)[0][positions]
            todo = []
            for (order, _), me, other in zip(pricing, mine, pm):
                left = order[~f["priced"][order]]
                if max(me[1] - me[0], other[1] - other[0]) > SOLVE_TOLERANCE * max(1.0, abs(me[0])) and left.size:
                    todo.append(left[: max(order.size - left.size, 1)])  # twice as many priced
            if not todo:
                break
            self._price(f, np.unique(np.concatenate(todo)))
        self._solved["policy"] = chosen
        def value(name: str, root: np.ndarray) -> PolicyValue:
            return PolicyValue(name, *(float(root[i]) for i in (0, 2, 3, 4)))

        return [(value("bayes-adaptive", me), value("posterior-mean", other)) for me, other in zip(mine, pm)]

    @property
    def policy(self) -> np.ndarray:
        """The slot at each decision node for each count vector of layers 0..H:
        [decisions, all count vectors] (layer N's vectors from ``layers`` offset)."""
        return self.solve()._solved["policy"]

    @cached_property
    def pm_policy(self) -> np.ndarray:
        """The posterior-mean robot's slots, laid out as :attr:`policy`."""
        return self.pm_slots(np.concatenate(self.layers.vectors))  # every layer at once

    def population_values(self) -> tuple[PolicyValue, PolicyValue]:
        """The values of this robot and of the posterior-mean robot on the population they
        are built for: the true value (the continuation after H by quadrature), its rigorous
        bracket, and the value on P_H (see the module docstring)."""
        return self.solve()._solved["population"]

    def human_values(self, theta: np.ndarray, robots: Sequence[str] = ("bayes-adaptive", "posterior-mean"),
                     measure: str | None = None, chunk: int = 256) -> dict[str, np.ndarray]:
        """Exact expected costs (or totals of ``measure``, e.g. ``number_of_human_errors``)
        against humans with known probabilities ``theta`` [M, K] (the robots do not know them),
        for ``robots`` among ``bayes-adaptive`` and ``posterior-mean``: [M] each."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        K = len(self.prior.actions)  # type: ignore[union-attr]
        if theta.shape[1] != K or np.any(theta < 0) or not np.allclose(theta.sum(axis=1), 1.0):
            raise InvalidGameError(f"theta must be rows of {K} probabilities summing to 1, got shape {theta.shape}")
        policies = {"bayes-adaptive": lambda: self.policy, "posterior-mean": lambda: self.pm_policy}
        unknown = [r for r in robots if r not in policies]
        if unknown:
            raise InvalidGameError(f"unknown robot {unknown[0]!r}; expected bayes-adaptive or posterior-mean")
        f = self.frontier
        out = {name: np.zeros(theta.shape[0]) for name in robots}
        for start in range(0, theta.shape[0], chunk):
            th = theta[start:start + chunk]
            frontier = np.zeros((self.table.n_states, f["plan_of"].size, th.shape[0]))
            for u, plan in enumerate(f["plans"]):
                cols = np.flatnonzero(f["plan_of"] == u)
                frontier[:, cols, :] = self._plan_values(plan, th, measure).T[:, None, :]
            for name in robots:
                root, _ = self._run(frontier, th, policies[name](), measure=measure)
                out[name][start:start + th.shape[0]] = root[0]
        return out

    # -- playing --------------------------------------------------------------------------------------
    def react(self, counts: Sequence[int], turn: Any, frozen: Sequence[int] | None = None) -> str:
        """The robot's action in ``turn``; ``counts``: the human actions seen before this
        iteration (the iteration's own is in ``turn.actions``); after H actions the plan of the
        posterior-mean estimate at the H-th (``frozen``: those counts)."""
        t = self.table
        n = t.node(turn.start, turn.actions)
        c = np.asarray(counts, dtype=np.int64)
        if c.sum() >= self.layers.H:
            if frozen is None or int(np.sum(frozen)) != self.layers.H:
                raise InvalidGameError(f"after {self.layers.H} human actions the robot keeps the plan of its estimate then: "
                                       "give those counts (frozen)")
            plan = self._plans(np.asarray(frozen, dtype=np.int64)[None, :])[0]
            return t.legal[n][int(plan[n])]
        N, v = self.layers.index(c)
        row = int(np.flatnonzero(t.decisions == n)[0])
        return t.legal[n][int(self.policy[row, self._flat["offset"][N] + v])]


def values_of_populations(task: Any, priors: Sequence[DirichletHuman], horizon: int = DEFAULT_HORIZON,
                      continuation: AdaptiveRobot | None = None) -> list[tuple[PolicyValue, PolicyValue]]:
    """Per prior, :meth:`BayesAdaptiveRobot.population_values` of its robot on ``task`` with
    ``horizon``, the priors solved together where they share their belief states: Dirichlet(alpha)
    after the counts n is Dirichlet(alpha + n), so two priors whose parameters differ by whole
    actions, alpha' = alpha + k, with the same total (the grid's populations, Dirichlet(1 + s I)
    with s I in whole actions) meet at the same beliefs at the same number of actions to go
    before their horizon. Their robots' problems are then one set of layers: those of the
    smallest such prior b (alpha = b + k for each) with the horizon H + |k|, from layer |k| on,
    each robot's root at its k (:meth:`BayesAdaptiveRobot._solve_roots`), the posterior-mean plans
    and the continuation's quadrature shared by construction (priors whose shared layers would
    exceed ``MAX_BELIEF_STATES`` are solved alone). ``continuation``: the posterior-mean robot
    whose plan cache they share (its prior is replaced; by default the optimal planner's)."""
    out: list[tuple[PolicyValue, PolicyValue] | None] = [None] * len(priors)
    groups: list[list[int]] = []
    alphas = [np.asarray(p.alpha, dtype=float) for p in priors]
    for i, a in enumerate(alphas):
        for g in groups:
            k = a - alphas[g[0]]
            if priors[i].actions == priors[g[0]].actions and np.array_equal(k, np.round(k)) and k.sum() == 0:
                g.append(i)
                break
        else:
            groups.append([i])
    H = _horizon(horizon)
    if not priors:
        return []
    if continuation is None:
        continuation = AdaptiveRobot(task, "optimal", priors[0])
    for g in groups:
        base = np.min([alphas[i] for i in g], axis=0)
        roots = np.array([alphas[i] - base for i in g])
        kappa = int(roots[0].sum())
        shared = (all(np.array_equal(base + r, alphas[i]) for r, i in zip(roots, g))
                  and math.comb(H + kappa + base.size, base.size) * continuation.table.n_states <= MAX_BELIEF_STATES)  # type: ignore[union-attr]
        for members, ks in ([(g, roots)] if shared else [([i], np.zeros((1, base.size))) for i in g]):
            prior = replace(priors[members[0]], alpha=tuple(alphas[members[0]] - ks[0]))
            robot = BayesAdaptiveRobot(task, prior, H + int(ks[0].sum()), continuation=replace(continuation, prior=prior))
            for i, values in zip(members, robot._solve_roots(ks.astype(np.int64))):
                out[i] = values
    return out  # type: ignore[return-value]


#: Gauss-Jacobi nodes per coordinate of the Dirichlet quadrature of the continuation after H
QUADRATURE_NODES = 32
#: the continuation is priced by quadrature where it can move the robots' values by more than
#: this (relative): elsewhere it is held at its rigorous lower bound (see :meth:`BayesAdaptiveRobot.solve`)
SOLVE_TOLERANCE = 1e-10
#: the first vectors priced: those whose likelihood times bracket width adds up to all but this (relative)
FRONTIER_TOLERANCE = 1e-8


#: the Gauss-Jacobi rules computed so far: (nodes, p, q) -> (x, w) (see :func:`_jacobi_rules`), at most MAX_RULES
MAX_RULES = 65536
_RULES: dict[tuple[int, float, float], tuple[np.ndarray, np.ndarray]] = {}
register_cache(_RULES.clear)


def _jacobi_rules(n: int, pq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each row (p, q) of ``pq`` [U, 2], nodes x in (0, 1) and weights w (summing to 1) with
    sum w f(x) = E[f(X)], X ~ Beta(p, q), for f(x) = g(x) / (x^i (1 - x)^j) with g a polynomial of
    degree < 2n and i, j in {0, 1} where p > 1, q > 1 (the shifted weight x^(p - 1 - i)(1 - x)^(q - 1 - j):
    a value that grows like 1 / theta_a as theta_a -> 0 is integrated as a polynomial): [U, n]
    each; the rules not computed before are computed at once (:func:`_gauss_jacobi`) and kept."""
    keys = [(n, float(p), float(q)) for p, q in pq]
    missing = np.array([k[1:] for k in dict.fromkeys(keys) if k not in _RULES], dtype=float).reshape(-1, 2)
    if len(_RULES) + len(missing) > MAX_RULES:  # a long process: start the store anew rather than grow without bound
        _RULES.clear()
        missing = np.array(list(dict.fromkeys(k[1:] for k in keys)), dtype=float).reshape(-1, 2)
    if missing.size:
        p, q = missing[:, 0], missing[:, 1]
        i, j = (p > 1.0).astype(float), (q > 1.0).astype(float)
        t, w = _gauss_jacobi(n, q - 1.0 - j, p - 1.0 - i)
        x = (1.0 + t) / 2.0
        w = w * x ** i[:, None] * (1.0 - x) ** j[:, None]
        w = w / w.sum(axis=1, keepdims=True)
        _RULES.update(((n, float(a), float(b)), (xa, wa)) for a, b, xa, wa in zip(p, q, x, w))
    rules = [_RULES[k] for k in keys]
    return np.array([r[0] for r in rules]).reshape(len(keys), n), np.array([r[1] for r in rules]).reshape(len(keys), n)


def _gauss_jacobi(n: int, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The n-point Gauss rules of the weights (1 - t)^a (1 + t)^b on (-1, 1), one per entry of a and
    b [U], weights up to a constant: [U, n] each. Golub-Welsch on the monic Jacobi recurrence (no
    normalising constant 2^(a + b + 1) B(a + 1, b + 1), which overflows for a population of
    thousands of actions): the nodes are the eigenvalues of the symmetric tridiagonal Jacobi matrix
    J (every rule's at once), the weights the Christoffel numbers 1 / sum_k p_k(t)^2 of its
    orthonormal polynomials (J's recurrence), which are the squared first components of J's
    normalised eigenvectors."""
    k = np.arange(n, dtype=float)[None, :]
    a, b = np.asarray(a, dtype=float)[:, None], np.asarray(b, dtype=float)[:, None]
    s = 2.0 * k + a + b
    with np.errstate(invalid="ignore", divide="ignore"):
        diagonal = np.where(k == 0, (b - a) / (a + b + 2.0), (b * b - a * a) / (s * (s + 2.0)))
        m, sm = k[:, 1:], s[:, 1:]
        off = np.sqrt(np.where(m == 1, 4.0 * (1 + a) * (1 + b) / ((2 + a + b) ** 2 * (3 + a + b)),
                               4.0 * m * (m + a) * (m + b) * (m + a + b) / (sm**2 * (sm + 1.0) * (sm - 1.0))))
    J = np.zeros((a.shape[0], n, n))
    r = np.arange(n)
    J[:, r, r] = diagonal
    J[:, r[:-1], r[1:]] = off
    J[:, r[1:], r[:-1]] = off
    t = np.linalg.eigvalsh(J)
    previous, current = np.zeros_like(t), np.ones_like(t)
    total = np.ones_like(t)
    for i in range(n - 1):
        previous, current = current, ((t - diagonal[:, i:i + 1]) * current - (off[:, i - 1:i] * previous if i else 0.0)) / off[:, i:i + 1]
        total += current * current
    return t, 1.0 / total


def stick_rules(beta: np.ndarray, nodes: int = QUADRATURE_NODES) -> tuple[np.ndarray, np.ndarray]:
    """The one-dimensional rules of :func:`dirichlet_quadrature`: per row of ``beta`` [m, K], the
    Gauss-Jacobi nodes and weights of each stick-breaking coordinate x_k ~ Beta(beta_k, sum_{j>k}
    beta_j) (:func:`_jacobi_rules`): [m, K - 1, nodes] each."""
    beta = np.atleast_2d(np.asarray(beta, dtype=float))
    m, K = beta.shape
    rest = np.cumsum(beta[:, ::-1], axis=1)[:, ::-1]  # sum_{j >= k} beta_j
    xs = np.zeros((m, K - 1, nodes))
    ws = np.zeros((m, K - 1, nodes))
    for k in range(K - 1):
        pairs = np.round(np.stack([beta[:, k], rest[:, k + 1]], axis=1), 12)
        unique, inverse = np.unique(pairs, axis=0, return_inverse=True)
        x, w = _jacobi_rules(int(nodes), unique)
        xs[:, k] = x[inverse.ravel()]
        ws[:, k] = w[inverse.ravel()]
    return xs, ws


def dirichlet_quadrature(beta: np.ndarray, nodes: int = QUADRATURE_NODES) -> tuple[np.ndarray, np.ndarray]:
    """A product Gauss-Jacobi rule for E[f(theta)], theta ~ Dirichlet(beta[m]) ([m, K]), by
    stick breaking: theta_1 = x_1, theta_k = x_k prod_{j<k} (1 - x_j), x_k ~ Beta(beta_k,
    sum_{j>k} beta_j) independent (:func:`stick_rules`). Returns the points [m, nodes^(K-1), K]
    and weights [m, nodes^(K-1)]."""
    xs, ws = stick_rules(beta, nodes)
    m, K = xs.shape[0], xs.shape[1] + 1
    grid = (nodes,) * (K - 1)
    theta = np.zeros((m, *grid, K))
    weights = np.ones((m, *grid))
    left = np.ones((m, *grid))
    for k in range(K - 1):
        along = (m, *(nodes if j == k else 1 for j in range(K - 1)))  # coordinate k varies along axis k + 1 of the grid
        xk = xs[:, k].reshape(along)
        theta[..., k] = left * xk
        left = left * (1.0 - xk)
        weights = weights * ws[:, k].reshape(along)
    theta[..., K - 1] = left
    return theta.reshape(m, -1, K), weights.reshape(m, -1)


def _lgamma(x: Any) -> np.ndarray:
    """log Gamma(x), elementwise (:func:`math.lgamma`)."""
    return np.asarray(np.frompyfunc(math.lgamma, 1, 1)(np.asarray(x, dtype=float)), dtype=float)


def _dirichlet_ratio(beta: np.ndarray, B: np.ndarray, subset: np.ndarray, a: int) -> np.ndarray:
    """Per row of ``beta`` [m, K] (and subset [m, K] or [K]): E[theta_a / theta_S] under
    Dirichlet(beta), for a not in S: beta_a / (beta_S - 1) (inf when beta_S <= 1); E[1 / theta_S]
    for a = -1: (B - 1) / (beta_S - 1); 1 / theta_S = 1 when S holds every action."""
    subset = np.broadcast_to(subset, beta.shape)
    beta_s = (beta * subset).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(beta_s > 1, (beta[:, a] if a >= 0 else B - 1) / (beta_s - 1), np.inf)
    return np.where(subset.all(axis=1), 0.0 if a >= 0 else 1.0, ratio)


def _masked(values: np.ndarray, mask: np.ndarray, largest: bool) -> np.ndarray:
    """The largest (smallest) of ``values`` [m, S] over the states of ``mask`` per row (-inf
    (+inf) where none)."""
    return np.where(mask, values, -np.inf).max(axis=1) if largest else np.where(mask, values, np.inf).min(axis=1)


def _drift_bound(phi: np.ndarray, delta: np.ndarray, C: np.ndarray, C0: np.ndarray, beta: np.ndarray, B: np.ndarray,
                 upper: bool) -> np.ndarray:
    """A bound [m, S] of E[V^pi_theta(s)] over Dirichlet(beta[m]) for a fixed plan (see the module
    docstring), from Phi [m, S] (the plan's value at the estimate), Delta [m, K, S] (how much the
    learned action a lowers Phi's expectation at s), C [K, S] and C0 [S] (the iteration's expected
    cost given a, and without the learned human).

    With S_s the actions that lower Phi at s: E_theta[c | s] / delta_s(theta) lies between
    min_{a in S} C_a / Dmax + sum_{a not in S} (C_a / Dmax) theta_a / theta_S + (C0 / Dmax) / theta_S
    and the same with max_{a in S} C_a and Dmin. ``upper``: Phi times the sum over the groups of
    states with the same S of the expectation of the largest (Phi M is then a supersolution: the
    value is below it; inf if an action can raise Phi's expectation or a state has no lowering
    action). Otherwise Phi times the expectation of the smallest over the states with a positive
    drift, every S replaced by their union (Phi / Lambda is then a subsolution: the value is above
    it). The expectations are closed forms (:func:`_dirichlet_ratio`); all rows at once."""
    m, K, S = delta.shape
    costs = [*(np.broadcast_to(C[a], (m, S)) for a in range(K)), np.broadcast_to(C0, (m, S))]  # per a, then -1
    with np.errstate(divide="ignore", invalid="ignore"):
        if upper:
            tol = 1e-9 * np.maximum(1.0, np.abs(phi).max(axis=1))[:, None, None]
            lowering = delta > tol
            moving = lowering.any(axis=1)
            refused = np.any(delta < -tol, axis=(1, 2)) | ~np.all(moving | (C.max(axis=0) + C0 <= 0)[None], axis=1)
            code = (lowering * (1 << np.arange(K))[None, :, None]).sum(axis=1)
            total = np.zeros(m)
            for c in range(1, 1 << K):
                subset = np.array([(c >> a) & 1 for a in range(K)], dtype=bool)
                member = moving & (code == c)
                present = member.any(axis=1)
                if not present.any():
                    continue
                dmin = delta[:, subset].min(axis=1)
                terms = _masked(C[subset].max(axis=0)[None] / dmin, member, True)
                for a in [*np.flatnonzero(~subset), -1]:
                    weight = _masked(costs[a] / dmin, member, True)
                    terms = terms + np.where(weight > 0, weight * _dirichlet_ratio(beta, B, subset, int(a)), 0.0)
                total += np.where(present, terms, 0.0)
            return np.where(refused[:, None], np.inf, phi * total[:, None])
        lowering = delta > 0  # every state with any drift constrains Lambda: more states, a smaller (safe) floor
        moving = lowering.any(axis=1)
        union = (lowering & moving[:, None, :]).any(axis=2)  # [m, K]
        dmax = delta.max(axis=1)
        floor = _masked(np.where(lowering, C[None], np.inf).min(axis=1) / dmax, moving, False)
        for a in [*range(K), -1]:
            weight = _masked(costs[a] / dmax, moving, False)
            add = (weight > 0) & (~union[:, a] if a >= 0 else True)
            floor = floor + np.where(add, weight * _dirichlet_ratio(beta, B, union, a), 0.0)
        return np.where(moving.any(axis=1)[:, None], phi * floor[:, None], 0.0)


def play_bayes_game(robot: BayesAdaptiveRobot, theta: Sequence[float], rng: np.random.Generator) -> tuple[float, tuple[str, ...]]:
    """One game of the Bayes-adaptive robot through the core turn loop against a human with
    probabilities ``theta`` (over the prior's actions), who draws each action with ``rng`` from
    theta restricted to the turn's legal actions and renormalised: (total time, the human's
    actions played)."""
    from hrcopt.core.task import by_agent, play_task

    actions = robot.prior.actions  # type: ignore[union-attr]
    theta = np.asarray(theta, dtype=float)
    counts = np.zeros(len(actions), dtype=np.int64)
    state: dict[str, Any] = {"frozen": None, "seen": [], "before": counts.copy()}

    def human(turn) -> str:  # noqa: ANN001
        legal = turn.legal_actions()
        p = np.array([theta[actions.index(x)] for x in legal])
        a = legal[min(int(np.searchsorted(np.cumsum(p / p.sum()), rng.random(), side="right")), len(legal) - 1)]
        state["before"] = counts.copy()
        counts[actions.index(a)] += 1
        state["seen"].append(a)
        if counts.sum() == robot.layers.H:
            state["frozen"] = counts.copy()
        return a

    def decide(turn) -> str:  # noqa: ANN001
        return robot.react(state["before"], turn, state["frozen"])

    choosers = {a.name: (human if a.name == robot.human else decide) for a in robot.task.agents}
    played = play_task(robot.task, by_agent(choosers))
    return played.time, tuple(state["seen"])
