"""The Bayes-adaptive robot against theory: never worse in expectation than the posterior-mean
robot on its population (true values), never worse than any other count-dependent robot
(random ones), the layers' exact values equal the exact evaluator and the Monte Carlo of the
core turn loop, the urn's value is the average over the population's humans (de Finetti), the
brackets hold, the value reported is the built robot's true value (against an independent
continuation after H), and the robot works on a task that is not the paper's."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from hrcopt.core.agents import Action, Agent
from hrcopt.core.iteration import Iteration
from hrcopt.errors import InvalidGameError, InvalidProbabilityError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.bayesian import DirichletHuman
from hrcopt.methods.tabular import DECISION, LEAF, tabulate
from hrcopt.sim.adaptive import AdaptiveRobot, simulate_adaptive
from hrcopt.sim.bayes_adaptive import (TIE_BREAK, BayesAdaptiveRobot, count_layers, dirichlet_quadrature, play_bayes_game,
                                      values_of_populations)
from hrcopt.sim.exact import evaluate
from hrcopt.sim.optimal import optimal_robot
from hrcopt.tasks.assembly import AssemblyTask, AssemblyTeamTask, Durations


#: the posterior-mean robot's estimate is rounded to this grid in the fast tests (0.01 by default: 100 times
#: more plans to solve)
COARSE = 0.05


def assembly(cubes: int, ratio: float = 5.0, passes: float = 0.0, correction: str = "immediate",
             last_slot_errors: bool = True) -> AssemblyTask:
    return AssemblyTask(Durations.from_ratio(ratio).with_passes(human=passes), cubes, correction, last_slot_errors)


def test_count_layers_hold_every_count_vector_once():
    layers = count_layers(3, 6)
    for N, v in enumerate(layers.vectors):
        assert v.shape == ((N + 1) * (N + 2) // 2, 3) and np.all(v.sum(axis=1) == N)
        assert len({tuple(r) for r in v}) == v.shape[0]
    for N in range(6):
        for a in range(3):
            step = layers.vectors[N].copy()
            step[:, a] += 1
            assert np.array_equal(layers.vectors[N + 1][layers.up[N][a]], step)
    assert layers.index((1, 2, 0)) == (3, [tuple(r) for r in layers.vectors[3]].index((1, 2, 0)))


CASES = [(4, 5.0, 0.0, (2.0, 1.0, 1.0)), (4, 5.0, 0.0, (1.0, 2.0, 2.0)), (5, 3.0, 15.0, (2.0, 1.0, 1.0)),
         (3, 1.5, 0.0, (1.5, 1.5, 2.0)), (5, 4.0, 0.0, (3.0, 1.0, 1.0))]


@pytest.mark.parametrize("cubes, ratio, passes, alpha", CASES)
def test_never_worse_than_the_posterior_mean_robot_on_its_population(cubes, ratio, passes, alpha):
    robot = BayesAdaptiveRobot(assembly(cubes, ratio, passes), DirichletHuman(alpha), horizon=30, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.value <= pm.value + 1e-9 * pm.value
    assert bayes.low <= bayes.high and pm.low <= pm.high


def test_the_gain_is_real_somewhere():
    robot = BayesAdaptiveRobot(assembly(4, 5.0), DirichletHuman((2.0, 1.0, 1.0)), horizon=40, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert pm.value - bayes.value > 0.5  # seconds, exactly on P_H


def test_never_worse_than_random_count_dependent_robots():
    robot = BayesAdaptiveRobot(assembly(3, 3.0, 15.0), DirichletHuman((1.5, 1.0, 1.0)), horizon=12, resolution=COARSE)
    stack = np.stack([robot.frontier["F"]], axis=2)
    best, _ = robot._run(stack, None, robot.policy)
    rng = np.random.default_rng(0)
    t = robot.table
    width = np.array([len(t.legal[n]) for n in t.decisions])
    for _ in range(30):
        random_policy = (rng.random(robot.policy.shape) * width[:, None]).astype(np.int64)
        mixed = np.where(rng.random(robot.policy.shape) < 0.2, random_policy, robot.pm_policy)
        for policy in (random_policy, mixed):
            value, _ = robot._run(stack, None, policy)
            assert best[0] <= value[0] + 1e-9


def test_the_dirichlet_quadrature_has_the_dirichlet_moments():
    """E[theta], E[theta_a theta_b] and E[1 / theta_a] = (B - 1) / (beta_a - 1): the rule
    integrates a value that grows like 1 / theta_a (a plan that waits for the human's g) exactly,
    for a population of thousands of actions too."""
    beta = np.array([[2.0, 10.0, 1.0], [2.5, 1.3, 3.7], [3000.0, 5000.0, 2000.0]])  # the last overflowed scipy's constant
    theta, w = dirichlet_quadrature(beta, 12)
    B = beta.sum(axis=1)
    assert np.allclose(np.einsum("mq,mqk->mk", w, theta), beta / B[:, None], rtol=1e-13)
    second = np.einsum("mq,mq->m", w, theta[:, :, 0] * theta[:, :, 1])
    assert np.allclose(second, beta[:, 0] * beta[:, 1] / (B * (B + 1)), rtol=1e-12)
    for a in range(3):
        inverse = np.einsum("mq,mq->m", w, 1.0 / theta[:, :, a])
        finite = beta[:, a] > 1
        assert np.allclose(inverse[finite], (B[finite] - 1) / (beta[finite, a] - 1), rtol=1e-10)


def _tanh_sinh(level: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Double-exponential nodes x (and 1 - x, accurate near 1) and weights on (0, 1): exact to
    rounding for integrands analytic inside, whatever their endpoint singularities."""
    h = 2.0**-level
    t = np.arange(-4.0, 4.0 + h / 2, h)
    u = 0.5 * np.pi * np.sinh(t)
    x, rest = 1.0 / (1.0 + np.exp(-2 * u)), 1.0 / (1.0 + np.exp(2 * u))
    w = h * 0.5 * np.pi * np.cosh(t) / (2.0 * np.cosh(u) ** 2)
    keep = (x > 1e-300) & (rest > 1e-300)
    return x[keep], rest[keep], w[keep]


def _independent_value(robot: BayesAdaptiveRobot, policy: np.ndarray) -> float:
    """The robot's value with the continuation after H integrated without the robot's rule:
    E[V^plan_theta(s)] over theta ~ Dirichlet(alpha + v) by a tanh-sinh product rule over
    stick-breaking coordinates in the other order (theta_b = x, theta_w = (1 - x) y), each
    V^plan_theta by the plan's linear system (the evaluator the exact-evaluator test checks)."""
    from scipy import stats

    f = robot.frontier
    alpha = np.asarray(robot.prior.alpha)
    x, x1, w = _tanh_sinh()
    X, Y = np.meshgrid(x, x, indexing="ij")
    X1, Y1 = np.meshgrid(x1, x1, indexing="ij")
    W = np.outer(w, w)
    theta = np.stack([X1 * Y1, X1 * Y, X], axis=-1).reshape(-1, 3)  # (g, w, b)
    inside = theta.min(axis=1) > 1e-10  # beyond, a plan's system is singular to rounding; its mass < 1e-10
    theta = theta[inside]
    F = np.zeros_like(f["F"])
    for col, v in enumerate(robot.layers.vectors[robot.layers.H]):
        g, wa, b = alpha + v
        density = (W * np.exp(stats.beta.logpdf(X, b, g + wa) + stats.beta.logpdf(Y, wa, g))).ravel()[inside]
        values = robot._plan_values(f["plans"][f["plan_of"][col]], theta)
        F[:, col] = density @ values / density.sum()
    root, _ = robot._run(F[:, :, None], None, policy)
    return float(root[0, 0])


@pytest.mark.slow
def test_the_gain_reported_on_the_truncated_model_was_not_the_built_robots():
    """Two cubes at 1:3, Dirichlet(2, 10, 1), H = 8: the robot solved on the truncated model P_H
    (its value after H human actions the plan's value at the posterior mean) reported 88.27 s
    against the posterior-mean robot's 90.03 s (a gain of 1.76 s), but its true value is
    101.69 s against 90.26 s. The robot solved on the true continuation is within its bracket,
    and its bracket is not below the posterior-mean robot's: no gain is established."""
    from hrcopt.sim.bayes_population import gain_established, gain_message

    robot = BayesAdaptiveRobot(assembly(2, 3.0), DirichletHuman((2.0, 10.0, 1.0)), horizon=8)
    f = robot.solve().frontier  # the continuation priced where the robot's value needs it
    _, truncated_robot = robot._run(f["W"][:, :, None], None, None, TIE_BREAK)
    stack = np.stack([f["F"], f["L"], f["U"], f["W"]], axis=2)
    old = robot._run(stack, None, truncated_robot)[0][0]
    assert old[3] == pytest.approx(88.274, abs=1e-3) and old[0] == pytest.approx(101.693, abs=1e-3)
    assert old[1] <= old[0] <= old[2]
    bayes, pm = robot.population_values()
    assert pm.value == pytest.approx(90.258, abs=1e-3) and pm.truncated == pytest.approx(90.030, abs=1e-3)
    for v in (bayes, pm):
        assert v.low <= v.value <= v.high
    assert bayes.value <= pm.value
    assert not gain_established(bayes, pm) and gain_message(bayes, pm).startswith("warning: no gain established")


@pytest.mark.parametrize("alpha", [(2.0, 10.0, 1.0), (2.0, 1.0, 1.0), (1.5, 1.5, 2.0)])
def test_the_reported_value_is_an_independent_continuations(alpha):
    robot = BayesAdaptiveRobot(assembly(2, 3.0), DirichletHuman(alpha), horizon=4, resolution=COARSE)
    bayes, pm = robot.population_values()
    """Within 2 ms (values are reported to 10 ms): the Gauss-Jacobi rule's error where a Dirichlet
    parameter is near 1 (the corner singularity of a plan that waits for either of two actions)
    is 1.3 ms here at 32 nodes (1.9 ms for (2, 1, 1) at 16 nodes, 0.16 ms at 32)."""
    assert _independent_value(robot, robot.policy) == pytest.approx(bayes.value, abs=2e-3)
    assert _independent_value(robot, robot.pm_policy) == pytest.approx(pm.value, abs=2e-3)


def test_a_fixed_plan_is_valued_as_the_exact_evaluator_values_it():
    task = assembly(4, 3.0, 15.0)
    mean = np.array([0.5, 0.3, 0.2])
    robot = BayesAdaptiveRobot(task, DirichletHuman(tuple(1e7 * mean)), horizon=8)  # the estimate never moves
    plan = optimal_robot(task, None, {"human": HumanModel(0.5, 0.3)}, robot.table).policy
    assert np.all(robot.pm_policy == plan[robot.table.decisions][:, None])
    for theta in ([0.6, 0.2, 0.2], [0.2, 0.5, 0.3]):
        p = robot.table.chance_probabilities(lambda s, a, th=theta: HumanModel(th[0], th[1]).action_probabilities(s, a))
        exact = evaluate(robot.table, p, plan, ("number_of_human_errors",))
        values = robot.human_values(np.array([theta]))
        errors = robot.human_values(np.array([theta]), ("posterior-mean",), "number_of_human_errors")
        assert values["posterior-mean"][0] == pytest.approx(exact.mean, rel=1e-10)
        assert errors["posterior-mean"][0] == pytest.approx(exact.measures["number_of_human_errors"], rel=1e-9)


def test_exact_values_agree_with_the_games_of_the_core_turn_loop():
    task = assembly(4, 5.0)
    robot = BayesAdaptiveRobot(task, DirichletHuman((2.0, 1.0, 1.0)), horizon=30, resolution=COARSE)
    human = HumanModel(0.45, 0.25)
    exact = robot.human_values(np.array([[0.45, 0.25, 0.30]]))
    pm = simulate_adaptive(robot.continuation, human, games=4000, seed=3)
    assert abs(pm.adaptive.mean - exact["posterior-mean"][0]) < 4 * pm.adaptive.time.std() / np.sqrt(4000)
    rng = np.random.default_rng(8)
    times = [play_bayes_game(robot, (0.45, 0.25, 0.30), rng)[0] for _ in range(1500)]
    assert abs(np.mean(times) - exact["bayes-adaptive"][0]) < 4 * np.std(times) / np.sqrt(len(times))


#: values of the solver before it was vectorised (commit 36b1a45: one policy iteration per estimate,
#: numpy's linear systems, the continuation priced at every count vector), resolution 0.05:
#: (cubes, ratio, passes, alpha, H, last_slot_errors, (bayes value, low, high, posterior-mean value),
#: (bayes-adaptive, posterior-mean) against the human (0.5, 0.3, 0.2))
PREVIOUS_SOLVER = [
    (3, 3.0, 0.0, (2.0, 2.0, 2.0), 20, False, (144.0000014891725, 143.28271090927345, 145.31428862973723, 144.0000014891725), (99.84375, 99.84375)),
    (2, 3.0, 0.0, (2.0, 10.0, 1.0), 8, True, (90.00185037453357, 89.68816613133068, 90.21491975869412, 90.93746827301538), (80.4283695, 83.25052905)),
    (4, 5.0, 15.0, (2.0, 1.0, 1.0), 15, True, (314.2312719725659, 311.2918883505599, 324.4201837420432, 314.3075526737109), (259.7592337851621, 258.74495232421873)),
    (3, 5.0, 0.0, (2.0, 10.0, 1.5), 12, False, (168.58401102924165, 164.61661122018816, 175.74328109471725, 171.23255591275614), (133.660719979725, 128.15625)),
]


@pytest.mark.parametrize("cubes, ratio, passes, alpha, horizon, last_slot_errors, population, human", PREVIOUS_SOLVER)
def test_the_values_are_the_previous_solvers(cubes, ratio, passes, alpha, horizon, last_slot_errors, population, human):
    """The batched plans, the compiled loops and the continuation priced only where it matters
    give the values of the solver that did everything one by one, to 1e-9."""
    task = AssemblyTask(Durations.from_ratio(ratio).with_passes(human=passes), cubes, last_slot_errors=last_slot_errors)
    robot = BayesAdaptiveRobot(task, DirichletHuman(alpha), horizon, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert (bayes.value, bayes.low, bayes.high, pm.value) == pytest.approx(population, rel=1e-9)
    values = robot.human_values(np.array([[0.5, 0.3, 0.2]]))
    assert (values["bayes-adaptive"][0], values["posterior-mean"][0]) == pytest.approx(human, rel=1e-9)


def test_populations_whole_actions_apart_share_their_layers_and_keep_their_values():
    """Three priors whose parameters differ by whole actions with the same total (one set of layers,
    from the smallest (1, 1, 1) on) and one that does not (solved alone): each keeps the values of
    its robot solved alone, to the solver's tolerance (the shared layers price the continuation
    wherever any of them needs it)."""
    task = assembly(3, 3.0, last_slot_errors=False)
    priors = [DirichletHuman((2.0, 3.0, 1.0)), DirichletHuman((1.0, 4.0, 1.0)), DirichletHuman((3.0, 1.0, 2.0)),
              DirichletHuman((1.5, 2.0, 2.5))]
    shared = values_of_populations(task, priors, 20, AdaptiveRobot(task, "optimal", priors[0], COARSE))
    for prior, pair in zip(priors, shared):
        alone = BayesAdaptiveRobot(task, prior, 20, resolution=COARSE).population_values()
        for mine, theirs in zip(pair, alone):
            assert (mine.value, mine.low, mine.high, mine.truncated) == pytest.approx(
                (theirs.value, theirs.low, theirs.high, theirs.truncated), rel=1e-9)
    with pytest.raises(InvalidGameError, match="horizon"):
        values_of_populations(task, priors[:1], 0)


def test_priors_whose_shared_layers_would_be_too_large_are_solved_alone(monkeypatch):
    """Two cubes (2 states), H = 6: Dirichlet(1, 1, 3) and (3, 1, 1) share the layers of (1, 1, 1) up
    to 8 actions (165 count vectors, 330 belief states); with room for 200 belief states each is
    solved alone in its own 84 x 2, and has exactly its own robot's values."""
    import hrcopt.sim.bayes_adaptive as module

    task = assembly(2, 3.0, last_slot_errors=False)
    priors = [DirichletHuman((1.0, 1.0, 3.0)), DirichletHuman((3.0, 1.0, 1.0))]
    monkeypatch.setattr(module, "MAX_BELIEF_STATES", 200)
    values = values_of_populations(task, priors, 6, AdaptiveRobot(task, "optimal", priors[0], COARSE))
    for prior, pair in zip(priors, values):
        assert pair == BayesAdaptiveRobot(task, prior, 6, resolution=COARSE).population_values()


# -- the real puzzle's last slot (no error there): against an enumeration of histories --------------------------
def _simplex_rule() -> tuple[np.ndarray, np.ndarray]:
    """Points theta (g, w, b) on the simplex and Lebesgue weights: the tanh-sinh product rule
    over theta_b = x, theta_w = (1 - x) y, with the map's Jacobian (1 - x)."""
    x, x1, w = _tanh_sinh()
    X, Y = np.meshgrid(x, x, indexing="ij")
    X1, Y1 = np.meshgrid(x1, x1, indexing="ij")
    theta = np.stack([X1 * Y1, X1 * Y, X], axis=-1).reshape(-1, 3)
    weights = (np.outer(w, w) * X1).ravel()
    inside = theta.min(axis=1) > 1e-10
    return theta[inside], weights[inside]


def _plan_values(table, cost: np.ndarray, plan: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """V [Q, S] of a fixed plan against humans theta [Q, K] who play theta restricted to each
    turn's legal actions and renormalised, walking each state's iteration tree."""
    S, Q = table.n_states, theta.shape[0]
    actions = ("g", "w", "b")
    T = np.zeros((Q, S, S))
    c = np.zeros((Q, S))
    for s in range(S):
        stack = [(int(table.root[s]), np.ones(Q))]
        while stack:
            n, reach = stack.pop()
            if table.kind[n] == LEAF:
                c[:, s] += reach * cost[n]
                if table.next_state[n] != table.done:
                    T[:, s, table.next_state[n]] += reach
            elif table.kind[n] == DECISION:
                stack.append((int(table.children[n, plan[n]]), reach))
            else:
                legal = [actions.index(a) for a in table.legal[n]]
                for k, a in enumerate(legal):
                    stack.append((int(table.children[n, k]), reach * theta[:, a] / theta[:, legal].sum(axis=1)))
    return np.linalg.solve(np.eye(S)[None] - T, c[..., None])[..., 0]


def _enumerated_value(robot: BayesAdaptiveRobot) -> float:
    """The Bayes-adaptive optimum by enumerating the human's histories up to H, each weighted by
    its likelihood prod_t theta_(a_t) / theta_(R_t) (R_t the turn's legal actions) under the
    prior's density integrated on the simplex (no conjugacy, no aggregation, no layers); the
    robot's every action is open, removing a placed cube on the last slot too; after H the
    posterior-mean plan of the counts, valued over the history's posterior."""
    from hrcopt.humans.bayesian import rounded_key

    t = robot.table
    alpha = np.asarray(robot.prior.alpha)
    cost = t.cost(robot.weights)
    theta, weights = _simplex_rule()
    prior = weights * np.exp(np.log(theta) @ (alpha - 1))
    plans: dict = {}

    def frontier(s: int, like: np.ndarray, counts: np.ndarray) -> float:
        post = alpha + counts
        key = tuple(int(k) for k in rounded_key((post / post.sum())[None], robot.continuation.resolution)[0])
        if key not in plans:
            plans[key] = _plan_values(t, cost, robot.continuation.policy_for_key(key), theta)
        w = prior * like
        return float(w @ plans[key][:, s] / w.sum())

    def node(n: int, like: np.ndarray, counts: np.ndarray) -> float:
        if t.kind[n] == LEAF:
            nxt = int(t.next_state[n])
            return float(cost[n]) + (0.0 if nxt == t.done else state(nxt, like, counts))
        if t.kind[n] == DECISION:
            return min(node(int(c), like, counts) for c in t.children[n] if c >= 0)
        legal = [("g", "w", "b").index(a) for a in t.legal[n]]
        w = prior * like
        total = 0.0
        for k, a in enumerate(legal):
            step = theta[:, a] / theta[:, legal].sum(axis=1)
            p = float(w @ step / w.sum())
            total += p * node(int(t.children[n, k]), like * step, counts + np.eye(3, dtype=np.int64)[a])
        return total

    def state(s: int, like: np.ndarray, counts: np.ndarray) -> float:
        return frontier(s, like, counts) if counts.sum() == robot.layers.H else node(int(t.root[s]), like, counts)

    return state(0, np.ones(theta.shape[0]), np.zeros(3, dtype=np.int64))


@pytest.mark.parametrize("last_slot_errors", [False, True])
@pytest.mark.parametrize("cubes, ratio, passes, alpha", [(2, 5.0, 15.0, (2.0, 3.0, 2.0)), (2, 3.0, 0.0, (3.0, 1.5, 1.5)),
                                                         (3, 5.0, 0.0, (2.0, 10.0, 1.5))])
def test_the_layers_are_the_enumerated_optimum_on_the_real_puzzles_last_slot(cubes, ratio, passes, alpha, last_slot_errors):
    """Populations where learning pays (the Bayes-adaptive robot 0.1-9 s below the posterior-mean
    one at H = 4): the layers' value is the enumeration's to 1e-7."""
    robot = BayesAdaptiveRobot(assembly(cubes, ratio, passes, last_slot_errors=last_slot_errors), DirichletHuman(alpha),
                               horizon=4, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert _enumerated_value(robot) == pytest.approx(bayes.value, rel=1e-7)


def test_on_the_last_slot_removing_a_placed_cube_is_left_out():
    """On the last empty slot the human plays g or w, and the robot's c there (removing a placed
    cube, when its g completes the task) is the only action left out, and never played."""
    robot = BayesAdaptiveRobot(assembly(2, 3.0, last_slot_errors=False), DirichletHuman((2.0, 3.0, 1.5)), horizon=6,
                               resolution=COARSE)
    t = robot.table
    last = [s for s, b in enumerate(t.states) if b.placed == 1 and not b.wrong]
    assert robot.legal_mask[last].tolist() == [[True, True, False]]
    refused = [(t.legal[n][k], t.states[int(t.node_state[n])].placed) for n, k in zip(*np.nonzero(~robot.allowed & (t.children >= 0)))]
    assert refused and all(a == "c" and placed == 1 for a, placed in refused)
    rows = np.flatnonzero(np.isin(t.decisions, np.flatnonzero(t.node_state == last[0])))
    assert robot.allowed[t.decisions[rows][:, None], robot.policy[rows]].all()


@pytest.mark.parametrize("games", [pytest.param(3000), pytest.param(20000, marks=pytest.mark.slow)])
def test_the_policy_played_on_the_real_puzzle_has_its_value(games):
    """Humans drawn from the population play the real puzzle (no error on the last slot) against
    the robot's policy through the core turn loop: their mean time is the robot's true value."""
    alpha = (2.0, 10.0, 1.5)
    robot = BayesAdaptiveRobot(assembly(2, 3.0, last_slot_errors=False), DirichletHuman(alpha), horizon=8, resolution=COARSE)
    bayes, _ = robot.population_values()
    rng = np.random.default_rng(5)
    times = np.array([play_bayes_game(robot, rng.dirichlet(alpha), rng)[0] for _ in range(games)])
    assert abs(times.mean() - bayes.value) < 4 * times.std() / np.sqrt(games)


@pytest.mark.parametrize("humans", [pytest.param(3000), pytest.param(20000, marks=pytest.mark.slow)])
def test_the_urn_is_the_average_over_the_population_and_the_bracket_holds(humans):
    robot = BayesAdaptiveRobot(assembly(3, 3.0), DirichletHuman((4.0, 2.0, 2.0)), horizon=25, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.high - bayes.low < 1e-3 * bayes.value
    theta = np.random.default_rng(2).dirichlet((4.0, 2.0, 2.0), humans)
    values = robot.human_values(theta)
    for name, v in (("bayes-adaptive", bayes), ("posterior-mean", pm)):
        mc = values[name]
        se = mc.std() / np.sqrt(mc.size)
        assert v.low - 4 * se <= mc.mean() <= v.high + 4 * se


# -- a task that is not the paper's: two human actions, a tray of three parts -----------------------------
@dataclass(frozen=True)
class Progress:
    robots: tuple[str, ...] = ("arm",)

    def task_progress(self, profile, agent):  # noqa: ANN001, ANN201
        return 1.0 if profile.actions[agent] == "pick" else 0.0


@dataclass(frozen=True)
class Tray:
    task: object = field(compare=False, hash=False)
    parts: int = 0

    @property
    def complete(self) -> bool:
        return self.parts >= 3

    def iteration(self):  # noqa: ANN201
        return Iteration(self.task.agents, Progress(), 40.0, "sequential", state=self)

    def legal_actions(self, agent: int):  # noqa: ANN201
        return self.task.agents[agent].action_names

    def apply(self, agent: int, action: str):  # noqa: ANN201
        return Tray(self.task, self.parts + (action == "pick"))

    def __hash__(self) -> int:
        return hash(self.parts)

    def __eq__(self, other) -> bool:  # noqa: ANN001
        return isinstance(other, Tray) and other.parts == self.parts


class TrayTask:
    name = "tray"
    order = "sequential"
    agents = (Agent("operator", "human", (Action("pick", 10.0, units=1.0), Action("idle", 5.0))),
              Agent("arm", "robot", (Action("pick", 30.0, units=1.0), Action("idle", 0.0))))
    metric_sets: dict = {}
    behaviour: dict = {}

    def initial_state(self) -> Tray:
        return Tray(self)


def test_any_finite_task_with_one_human():
    task = TrayTask()
    assert tabulate(task).n_states == 3
    robot = BayesAdaptiveRobot(task, DirichletHuman((1.5, 1.5), None, ("pick", "idle")), horizon=25, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.value <= pm.value + 1e-9 and np.isfinite(bayes.high)
    values = robot.human_values(np.array([[0.9, 0.1], [0.2, 0.8]]))
    assert values["bayes-adaptive"].shape == (2,)


def test_bad_input_raises_our_errors():
    with pytest.raises(InvalidGameError, match="one human"):
        BayesAdaptiveRobot(AssemblyTeamTask(), DirichletHuman(), horizon=5, human="human1")
    with pytest.raises(InvalidGameError, match="horizon"):
        BayesAdaptiveRobot(assembly(2), DirichletHuman(), horizon=0)
    with pytest.raises(InvalidProbabilityError, match=r"metric 'effort' must be in \[0, 1\] \(Eq. 7\), got -0.5"):
        BayesAdaptiveRobot(assembly(2), DirichletHuman(), horizon=5, objective={"time": 1.0, "effort": -0.5})
    robot = BayesAdaptiveRobot(assembly(2), DirichletHuman(), horizon=5)
    with pytest.raises(InvalidGameError, match="probabilities"):
        robot.human_values(np.array([[0.5, 0.2]]))


@pytest.mark.slow
def test_never_worse_at_the_default_resolution_on_five_cubes():
    for alpha in ((1.0, 1.0, 1.0), (2.0, 1.0, 1.0), (1.0, 2.0, 2.0)):
        robot = BayesAdaptiveRobot(assembly(5, 3.0, 15.0), DirichletHuman(alpha), horizon=60)
        bayes, pm = robot.population_values()
        assert bayes.value <= pm.value + 1e-9 * pm.value
