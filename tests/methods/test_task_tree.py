"""Whole-task game trees: the task protocol unrolled over d iterations, against the turn loop
(its structure), the exact evaluator (its value under a policy) and the Bellman method (its
value under the robot's choice)."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.core.task import Turn
from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.methods.bellman import evaluate_task_policy, solve_task
from hrcopt.methods.tabular import DECISION, LEAF, tabulate
from hrcopt.methods.task_tree import BYTES_PER_NODE, unroll
from hrcopt.metrics import C1, C2
from hrcopt.sim.exact import evaluate
from hrcopt.tasks.assembly.points import case_policy
from hrcopt.tasks.assembly import AssemblyTask, Durations

DURATIONS = Durations.from_ratio(3)
TIME = {"time_to_completion": 1.0}


def setup(cubes=4, correction="immediate", model=HumanModel(0.6, 0.2)):
    table = tabulate(AssemblyTask(DURATIONS, cubes, correction))
    return table, table.chance_probabilities(model.action_probabilities), table.cost(TIME)


@pytest.mark.parametrize("d", [1, 2, 3, 4, 5])
def test_nothing_forced_or_complete_gives_the_full_tree(d):
    """12 cubes, corrections deferred: within 6 iterations every node has its 3 branches, so the
    tree has 9**d leaves and (9**d - 1) / 2 chance and choice nodes."""
    table, _, _ = setup(12, "deferred")
    counts = unroll(table, d).counts
    assert counts["leaves"] == 9**d == counts["horizon"]
    assert counts["chance"] + counts["decision"] == (9**d - 1) // 2
    assert counts["nodes"] == (9**d - 1) // 2 + 9**d


def test_six_iterations_of_the_puzzle_have_797161_nodes():
    table, _, _ = setup(12, "deferred")
    assert unroll(table, 6).n_nodes == 797_161


def walk(state, iterations, weights_cost):
    """The tree by the core turn loop: (nodes, leaves, {(leaf path): path cost})."""
    from hrcopt.metrics import iteration_cost

    counts = {"nodes": 0, "complete": 0, "horizon": 0}
    paths = {}

    def play(turn, left, path, cost):
        counts["nodes"] += 1
        if turn.agent is None:
            cost += iteration_cost(turn.record(), weights_cost)
            nxt = turn.state
            if nxt.complete or left == 1:
                counts["complete" if nxt.complete else "horizon"] += 1
                paths[path] = cost
                return
            counts["nodes"] -= 1  # the iteration's end is the next iteration's root: one node
            play(Turn.begin(nxt), left - 1, path, cost)
            return
        for a in turn.legal_actions():
            play(turn.play(a), left, path + (a,), cost)

    play(Turn.begin(state), iterations, (), 0.0)
    return counts, paths


@pytest.mark.parametrize("cubes, correction, d", [(2, "immediate", 3), (3, "deferred", 3), (4, "immediate", 4)])
def test_the_tree_is_the_turn_loop_unrolled(cubes, correction, d):
    table, _, cost = setup(cubes, correction)
    tree = unroll(table, d)
    counts, paths = walk(table.states[0], d, TIME)
    assert tree.counts["nodes"] == counts["nodes"]
    assert tree.counts["complete"] == counts["complete"] and tree.counts["horizon"] == counts["horizon"]
    leaves = tree.kind == LEAF
    assert sorted(tree.path_costs(cost)[leaves]) == pytest.approx(sorted(paths.values()))


def test_value_equals_the_exact_evaluator_when_every_game_ends_within_d():
    """No errors (I3 = 0): the C1 and C2 robots place a cube or two every iteration, so 4
    iterations finish a 4-cube puzzle; the tree's value under each policy is the exact mean."""
    table, p, cost = setup(4, "immediate", HumanModel(0.7, 0.3))
    tree = unroll(table, 4)  # its horizon leaves follow a human error or a robot wait: probability 0 here
    for case in (C1, C2):
        slots = case_policy(case, 4, DURATIONS).slots(table)
        exact = evaluate(table, p, slots).mean
        assert tree.solve(p, cost, policy=slots).value == pytest.approx(exact, rel=1e-12)
    # C2 waits after a good human action: 3 iterations do not always finish the puzzle
    assert unroll(table, 3).solve(p, cost, policy=slots).value < exact - 1


@pytest.mark.parametrize("d", [1, 2, 3, 5])
def test_value_under_a_policy_equals_the_exact_evaluator(d):
    """The horizon's leaves worth the policy's exact expected cost to complete: the tree's value
    under the policy is its exact mean time, whatever d (the Bellman equation, unrolled)."""
    table, p, cost = setup(4, "immediate")
    for case in (C1, C2):
        slots = case_policy(case, 4, DURATIONS).slots(table)
        exact = evaluate(table, p, slots).mean
        values, proper = evaluate_task_policy(table, p[None], slots[None], cost, np.ones((1, table.n_states), dtype=bool))
        assert proper[0]
        remaining = values[0]
        assert tree_value(table, d, p, cost, remaining, slots) == pytest.approx(exact, rel=1e-10)


def tree_value(table, d, p, cost, terminal, policy=None):
    return unroll(table, d).solve(p, cost, terminal, policy).value


@pytest.mark.parametrize("correction", ["immediate", "deferred"])
def test_the_robot_choosing_over_the_optimal_values_is_optimal(correction):
    table, p, cost = setup(4, correction)
    plan = solve_task(table, p, cost)
    for d in (1, 2, 3):
        tree = unroll(table, d)
        values = tree.solve(p, cost, plan.values)
        assert values.value == pytest.approx(plan.expected_cost, rel=1e-10)
        assert values.value == pytest.approx(evaluate(table, p, plan.policy).mean, rel=1e-10)
        # the first iteration's choices are Eq. 8's (where the minimum is unique)
        for x in np.flatnonzero(tree.kind[: tree.levels[2].stop] == DECISION):
            assert values.choice[x] == plan.policy[tree.node[x]]


@pytest.mark.parametrize("d", [1, 2, 4, 6])
def test_horizon_zero_is_the_cost_of_the_first_d_iterations(d):
    """Terminal value 0: the expected cost of the first d iterations, sum_k (P^k r)(s0), from
    the transition matrix of the exact evaluator's chain."""
    table, p, cost = setup(3, "immediate")
    slots = case_policy(C2, 3, DURATIONS).slots(table)
    P, reach = table.transition(table.edge_weights(p, slots))
    leaves = table.leaves
    r = np.zeros(table.n_states)
    np.add.at(r, table.node_state[leaves], reach[leaves] * cost[leaves])
    mass = np.zeros(table.n_states)
    mass[0] = 1.0
    expected = 0.0
    for _ in range(d):
        expected += mass @ r
        mass = mass @ P[:, : table.n_states]
    assert tree_value(table, d, p, cost, None, slots) == pytest.approx(expected, rel=1e-12)


def test_bad_input():
    table, p, cost = setup(2)
    with pytest.raises(InvalidGameError, match="iterations must be an integer >= 1"):
        unroll(table, 0)
    # refused before it is built, with its size: counted over the keys, the built tree's own
    nodes = unroll(table, 5).n_nodes
    with pytest.raises(InvalidGameError, match=f"has {nodes:,} nodes, about {nodes * BYTES_PER_NODE / 2**20:.1f} MiB "
                       "to build and solve .* at most 100 nodes"):
        unroll(table, 5, max_nodes=100)
    with pytest.raises(InvalidGameError, match="one per state"):
        unroll(table, 1).solve(p, cost, np.zeros(1))


def test_transitions_of_many_problems_are_each_problems_own():
    """TaskTable.transition over a stack of problems (two humans, C1 and C2) is each problem's
    own, and every state's row of P sums to 1 (the iteration ends in some state or completes)."""
    table, p, _ = setup(3, "immediate")
    q = table.chance_probabilities(HumanModel(0.3, 0.5).action_probabilities)
    slots = np.stack([case_policy(case, 3, DURATIONS).slots(table) for case in (C1, C2)])
    P, reach = table.transition(table.edge_weights(np.stack([p, q]), slots))
    for k, (pk, sk) in enumerate(zip((p, q), slots)):
        Pk, rk = table.transition(table.edge_weights(pk, sk))
        np.testing.assert_array_equal(P[k], Pk)
        np.testing.assert_array_equal(reach[k], rk)
        np.testing.assert_allclose(Pk.sum(axis=1), 1.0, rtol=1e-12)


def test_a_tree_too_large_is_refused_with_its_size_before_it_is_built():
    """The 12-cube puzzle over 9 iterations: 580,907,503 nodes, counted over the keys (the
    count matches the built tree's at d <= 8, test above and below), refused with its size
    and memory before anything per node is allocated; 10**6 iterations: a lower bound."""
    import tracemalloc

    table, _, _ = setup(12, "deferred")
    tracemalloc.start()
    with pytest.raises(InvalidGameError, match=r"9 iterations has 580,907,503 nodes, about 11\.9 GiB to build and "
                       r"solve \(22 bytes a node\); at most 100,000,000 nodes"):
        unroll(table, 9)
    with pytest.raises(InvalidGameError, match=r"1000000 iterations has more than [\d.]+e\+\d+ nodes"):
        unroll(table, 10**6)
    assert tracemalloc.get_traced_memory()[1] < 20 * 2**20
    tracemalloc.stop()


@pytest.mark.slow
def test_eight_iterations_of_the_puzzle_fit_and_give_the_optimal_cost():
    """d = 8 of the 12-cube puzzle: 64,565,668 nodes (about 1.3 GiB), built and solved; over
    the optimal V the root is worth the Bellman method's optimal cost, as at every d."""
    table, p, cost = setup(12, "deferred")
    plan = solve_task(table, p, cost)
    tree = unroll(table, 8)
    assert tree.n_nodes == tree.counts["nodes"] == 64_565_668
    assert tree.solve(p, cost, plan.values).value == pytest.approx(plan.expected_cost, rel=1e-10)
