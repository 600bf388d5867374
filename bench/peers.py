"""The framework's decision path beside the field's tools, in one run (not a test: the numbers
depend on the machine; compare the ratios). Run from the repository root with the ``bench``
extra installed (``pip install -e ".[bench]"``; Gambit's ``pygambit``, the ``gambit`` extra,
builds from source):

    python bench/peers.py [--random 20] [--seed 7]

The same iteration trees (Sec. 4.1): Figure 4's (t_h = 20 s, t_r = 60 s, t = 80 s) under C1 and
C2, the C3 tree with a human model (the human a chance node), and random trees of 2-4 agents
with 2-5 actions (generic utilities, one agent in four a chance node), each built and solved by

* hrcopt: ``decision_function("pief", "spe").decide(iteration, metrics)``, the framework path,
  three ways: ``memoised`` (as a robot meets it: the same inputs again, so the tree and its
  solution are looked up), ``all caches emptied`` (the same inputs, every cache of the library
  emptied before each call by ``hrcopt.core.memo.clear_caches``: profile table, subgame
  plan, utilities f_u and backward induction from scratch; a tree of at most 64 leaves is
  solved from the iteration without building the tree, ``hrcopt.strategies.nash.
  small_tree_solution``, a larger one through the tree's shape, the tree and its solution)
  and ``new inputs`` (durations drawn
  anew at every call, none seen before: Figure 4's t_h and t_r, a random tree's action
  durations; the iteration built in the call, the caches as earlier calls left them; for the
  C3 tree the C3 robot's iteration, with Eq. 15's t_C1 and t_C2 computed from the human model
  for the new durations, which the other two figures' iteration already holds: more work
  than they do, not a slower path); ``utilities``, the part of all caches emptied that is
  Eq. 7 alone (every cache emptied, then ``utility_table``: the profile table with the task's
  constraint G asked per profile and agent, the metric set's rules R per cell and the
  form, no tree and no solve); also
  the backward induction alone on the tree in array form (``solve``) and the readable
  recursion over node objects (``readable``);
* OpenSpiel (``pyspiel``): the tree loaded from its ``.efg`` text and solved by backward
  induction over OpenSpiel's states (the load is in the time: it is how the tree reaches it;
  OpenSpiel keeps nothing between calls, so its time is set beside both of hrcopt's figures
  without a cache: ``openspiel_over_emptied`` and ``openspiel_over_new``; its utilities are
  numbers in the ``.efg`` text, where hrcopt computes them from the rules, so
  ``openspiel_over_utilities`` is the most ``openspiel_over_emptied`` could be with a solve
  that cost nothing);
* nashpy: the induced normal form (two agents, at most 2,000 cells), its equilibria by vertex
  enumeration; an equilibrium is subgame perfect or not;
* Gambit (``pygambit``): the ``.efg`` text read and solved by ``logit_solve`` (its logit
  quantal-response limit: the subgame-perfect equilibrium of a generic perfect-information
  game; trees of at most 60 nodes: it takes seconds to minutes above).

Answers compared: each tool's equilibrium (the action chosen at every node, or the outcome)
against hrcopt's subgame-perfect one. Times are CPU time per call (``time.process_time``: the
machine is shared; other jobs' load does not enter), the median of 7 repetitions, and the
ratios to each of hrcopt's three figures are printed. It ends with one JSON line.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import os
import statistics
import sys
import time
import timeit

import numpy as np

from hrcopt import decision_function
from hrcopt.core import Action, Agent
from hrcopt.core.memo import clear_caches
from hrcopt.core.iteration import Iteration
from hrcopt.interop.gambit import infoset_label, to_efg
from hrcopt.methods.extensive import GameTree
from hrcopt.methods.normal_form import induced_normal_form
from hrcopt.metrics import C1, C2, C3
from hrcopt.strategies import SubgamePerfect
from hrcopt.tasks.assembly import AssemblyTask, Durations
from hrcopt.tasks.decisions import FrameworkRobot
from hrcopt.tasks.assembly import HumanModel

FIG4 = Durations((20, 0, 20), (60, 0, 60))
#: Gambit's logit_solve follows a path of quantal-response equilibria: 0.02-0.03 s on Figure 4's
#: tree, 2-120 s on the random trees of 85-421 nodes; it runs on trees of at most this many nodes.
GAMBIT_NODES = 60
SPE = decision_function("pief", "spe")


def per_call_us(fn, repeat: int = 7) -> tuple[float, float]:
    """(median, min) CPU microseconds per call: ``number`` calls per repetition so that one
    repetition lasts about 20 ms."""
    number = 1
    while True:
        t = timeit.timeit(fn, number=number, timer=time.process_time)
        if t > 0.02 or number >= 1_000_000:
            break
        number *= 4 if t < 0.002 else 2
    runs = [x / number * 1e6 for x in timeit.repeat(fn, number=number, repeat=repeat, timer=time.process_time)]
    return statistics.median(runs), min(runs)


class NoConstraint:
    def task_progress(self, profile, agent):  # noqa: ANN001, ANN201
        return 0.0


class TableRule:
    """A reward rule that is a table (random trees): R of agent i in a profile."""

    quantities = ()

    def __init__(self, table: dict) -> None:
        self.table = table

    def reward(self, profile, agent, progress, iteration):  # noqa: ANN001, ANN201
        return self.table[profile.actions][agent]


def fresh_values(low: float, high: float, seed: int):  # noqa: ANN201
    """Values in [low, high) on a 1e-6 grid, each drawn once (an endless iterator)."""
    rng = np.random.default_rng(seed)
    seen: set[float] = set()
    while True:
        for x in rng.uniform(low, high, size=4096):
            x = round(float(x), 6)
            if x not in seen:
                seen.add(x)
                yield x


def random_case(rng: np.random.Generator, k: int):  # noqa: ANN201
    """An iteration of 2-4 agents with 2-5 actions and generic utilities (U = R, the utility
    form being R itself), an agent in four drawn by chance; and a function building the same
    iteration with every action of the given duration."""
    from hrcopt.core.utility import MetricSet, UtilityFunction, WeightedReward

    n = int(rng.integers(2, 5))
    sizes = [int(rng.integers(2, 6)) for _ in range(n)]

    def agents_of(duration: float) -> tuple[Agent, ...]:
        return tuple(Agent(f"a{i}", "robot", tuple(Action(f"x{j}", duration) for j in range(m))) for i, m in enumerate(sizes))

    agents = agents_of(1.0)
    behaviour = {}
    for i, m in enumerate(sizes[:-1]):
        if rng.random() < 0.25:
            p = rng.dirichlet(np.ones(m))
            behaviour[f"a{i}"] = {f"x{j}": float(x) for j, x in enumerate(p / p.sum())}
    table = {combo: tuple(float(round(v, 3)) for v in rng.normal(size=n))
             for combo in itertools.product(*(a.action_names for a in agents))}
    metrics = MetricSet(f"random{k}", (WeightedReward(("random",), TableRule(table)),))
    utility = UtilityFunction(lambda duration, progress, reward, t: reward)
    iteration = Iteration(agents, NoConstraint(), 1.0, behaviour=behaviour)
    return iteration, metrics, utility, lambda duration: Iteration(agents_of(duration), NoConstraint(), 1.0, behaviour=behaviour)


# -- OpenSpiel -------------------------------------------------------------------------------
def openspiel_solve(text: str):  # noqa: ANN201
    """Load the .efg text and solve it by backward induction over OpenSpiel's states: the root's
    values and the chosen action label at every choice node (by history of labels)."""
    import pyspiel

    game = pyspiel.load_efg_game(text)
    plan: dict[tuple[str, ...], str] = {}

    def solve(state, history):  # noqa: ANN001, ANN202
        if state.is_terminal():
            return state.returns()
        if state.is_chance_node():
            total = None
            for action, p in state.chance_outcomes():
                v = solve(state.child(action), history + (state.action_to_string(pyspiel.PlayerId.CHANCE, action),))
                total = [p * x for x in v] if total is None else [t + p * x for t, x in zip(total, v)]
            return total
        player = state.current_player()
        best = best_value = None
        for action in state.legal_actions():
            label = state.action_to_string(player, action)
            v = solve(state.child(action), history + (label,))
            if best_value is None or v[player] > best_value[player] + 1e-12:
                best, best_value = label, v
        plan[history] = best
        return best_value

    return solve(game.new_initial_state(), ()), plan


# -- nashpy ----------------------------------------------------------------------------------
def nashpy_solve(tree: GameTree):  # noqa: ANN201
    """The induced normal form and its equilibria by vertex enumeration (two agents): every
    equilibrium of a nondegenerate game, the extreme ones of a degenerate game such as Figure 4's
    (its support enumeration over supports of every size would try 7 x 2**27 pairs)."""
    import nashpy

    nf = induced_normal_form(tree)
    A, B = nf.payoffs[..., 0], nf.payoffs[..., 1]
    return nf, list(nashpy.Game(A, B).vertex_enumeration())


def nashpy_answer(tree: GameTree, solution):  # noqa: ANN001, ANN201
    nf, equilibria = nashpy_solve(tree)
    plans = [dict(p) for p in nf.strategies[1]]
    spe_plans = 0
    found = False
    for x, y in equilibria:
        if np.count_nonzero(x > 1e-9) == 1 and np.count_nonzero(y > 1e-9) == 1:
            row, col = int(np.argmax(x)), int(np.argmax(y))
            profile = nf.action_profile((row, col))
            if profile == solution.profile:
                found = True
            plan = {**dict(nf.strategies[0][row]), **plans[col]}
            spe_plans += int(all(plan.get(h, a) == a for h, a in solution.plan.items()))
    return {"equilibria": len(equilibria), "subgame_perfect": spe_plans, "has_the_spe_outcome": found}


# -- Gambit ----------------------------------------------------------------------------------
def gambit_solve(text: str):  # noqa: ANN201
    import pygambit as gbt

    game = gbt.read_efg(io.StringIO(text))
    (eq,) = gbt.nash.logit_solve(game).equilibria
    return game, eq


def gambit_plan(game, eq, tree: GameTree):  # noqa: ANN001, ANN201
    histories = {infoset_label(n.history): n.history for n in tree.H}
    plan = {}
    for player in game.players:
        for infoset in player.infosets:
            probabilities = [float(eq[a]) for a in infoset.actions]
            plan[histories[infoset.label]] = list(infoset.actions)[int(np.argmax(probabilities))].label
    return plan


def available(module: str) -> bool:
    try:
        __import__(module)
        return True
    except ImportError:
        return False


def measure(name: str, iteration: Iteration, new_iteration, metrics, utility=None, given=None) -> dict:  # noqa: ANN001
    """One tree's row; ``new_iteration()`` is the same tree's iteration for inputs no call had."""
    d = SPE if utility is None else decision_function("pief", "spe", utility)
    tree = d.game(iteration, metrics)
    solution = d.decide(iteration, metrics)
    row: dict = {"tree": name, "agents": len(tree.agents), "nodes": tree.arrays.n_nodes,
                 "chance": any(p is not None for p in tree.arrays.probabilities)}

    def cold():
        clear_caches()  # every cache of the library
        return d.decide(iteration.with_state(None), metrics)

    def utilities():
        clear_caches()
        return d.utility.utility_table(iteration.with_state(None), metrics)

    def solve_only():
        tree.arrays.memo.clear()
        return SubgamePerfect().solve(tree)

    readable_tree = GameTree(tree.agents, tree.root)
    row["hrcopt_memoised_us"] = round(per_call_us(lambda: d.decide(iteration, metrics))[0], 3)
    if given:
        row["hrcopt_memoised_given_us"] = round(per_call_us(lambda: d.decide(iteration, metrics, given))[0], 3)
    row["hrcopt_emptied_us"] = round(per_call_us(cold)[0], 2)
    row["hrcopt_new_us"] = round(per_call_us(lambda: d.decide(new_iteration(), metrics))[0], 2)
    row["hrcopt_utilities_us"] = round(per_call_us(utilities)[0], 2)
    row["hrcopt_solve_us"] = round(per_call_us(solve_only)[0], 2)
    row["hrcopt_readable_us"] = round(per_call_us(lambda: SubgamePerfect().solve_readable(readable_tree))[0], 2)
    assert cold() == solution and SubgamePerfect().solve_readable(readable_tree).plan == solution.plan
    text = to_efg(tree)
    if available("pyspiel"):
        decimal = to_efg(tree, exact=False)  # OpenSpiel reads a fraction's terms as 64-bit integers
        values, plan = openspiel_solve(decimal)
        row["openspiel_us"] = round(per_call_us(lambda: openspiel_solve(decimal))[0], 2)
        row["openspiel_agrees"] = bool(np.allclose(values, solution.utilities) and plan == dict(solution.plan))
    if available("nashpy") and len(tree.agents) == 2:
        shape = induced_normal_form(tree).shape
        cells = int(np.prod(shape))
        if min(shape) == 1:
            row["nashpy"] = "skipped: one agent has a single plan (the other's best response is the answer)"
        elif cells <= 2_000:
            row["nashpy_us"] = round(per_call_us(lambda: nashpy_solve(tree), repeat=3)[0], 1)
            row["nashpy"] = nashpy_answer(tree, solution)
        else:
            row["nashpy"] = f"skipped: the induced normal form has {cells} cells (more than 2000)"
    if available("pygambit"):
        if tree.arrays.n_nodes <= GAMBIT_NODES:
            game, eq = gambit_solve(text)
            row["gambit_us"] = round(per_call_us(lambda: gambit_solve(text), repeat=3)[0], 1)
            row["gambit_agrees"] = gambit_plan(game, eq, tree) == dict(solution.plan)
        else:
            row["gambit"] = f"skipped: {tree.arrays.n_nodes} nodes (logit_solve takes seconds to minutes above {GAMBIT_NODES})"
    for peer in ("openspiel", "nashpy", "gambit"):
        if f"{peer}_us" in row:
            row[f"{peer}_over_memoised"] = round(row[f"{peer}_us"] / row["hrcopt_memoised_us"], 1)
            row[f"{peer}_over_emptied"] = round(row[f"{peer}_us"] / row["hrcopt_emptied_us"], 2)
            row[f"{peer}_over_new"] = round(row[f"{peer}_us"] / row["hrcopt_new_us"], 2)
            row[f"{peer}_over_utilities"] = round(row[f"{peer}_us"] / row["hrcopt_utilities_us"], 2)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random", type=int, default=20, help="random trees (default 20)")
    ap.add_argument("--seed", type=int, default=7, help="seed of the random trees (default 7)")
    args = ap.parse_args(argv)
    iteration = AssemblyTask(FIG4).iteration()
    model = HumanModel(0.6, 0.2)
    c3_robot = FrameworkRobot(C3, humans={"human": model})
    c3_iteration = c3_robot.iteration(AssemblyTask(FIG4).initial_state())
    t_h, t_r = fresh_values(5.0, 40.0, args.seed), fresh_values(41.0, 120.0, args.seed + 1)

    def new_task() -> AssemblyTask:
        th, tr = next(t_h), next(t_r)
        return AssemblyTask(Durations((th, 0, th), (tr, 0, tr)))

    rows = [measure("Figure 4, C1", iteration, lambda: new_task().iteration(), C1, given={"human": "g"}),
            measure("Figure 4, C2", iteration, lambda: new_task().iteration(), C2, given={"human": "g"}),
            measure("Figure 4, C3, human (0.6, 0.2) as chance", c3_iteration,
                    lambda: c3_robot.iteration(new_task().initial_state()), C3, given={"human": "g"})]
    rng = np.random.default_rng(args.seed)
    durations = fresh_values(0.5, 2.0, args.seed + 2)
    for k in range(args.random):
        it, metrics, utility, with_duration = random_case(rng, k)
        rows.append(measure(f"random {k}", it, lambda: with_duration(next(durations)), metrics, utility))
    for r in rows:
        peers = "  ".join(f"{p} {r[p + '_us']:.1f} us ({r[p + '_over_memoised']}x memoised, {r[p + '_over_emptied']}x "
                          f"emptied, {r[p + '_over_new']}x new)" for p in ("openspiel", "nashpy", "gambit") if p + "_us" in r)
        print(f"{r['tree']:<42} nodes {r['nodes']:>5}  hrcopt memoised {r['hrcopt_memoised_us']:.2f} us, all caches emptied "
              f"{r['hrcopt_emptied_us']:.1f} us (utilities {r['hrcopt_utilities_us']:.1f} us), new inputs {r['hrcopt_new_us']:.1f} us, solve {r['hrcopt_solve_us']:.1f} us, "
              f"readable {r['hrcopt_readable_us']:.1f} us  {peers}", file=sys.stderr)
    fig4 = rows[1]
    randoms = rows[3:]

    def med(key: str, among: list[dict]) -> float | None:
        values = [r[key] for r in among if key in r]
        return round(statistics.median(values), 2) if values else None

    summary = {
        "figure4_C2_memoised_us": fig4["hrcopt_memoised_us"], "figure4_C2_memoised_given_us": fig4.get("hrcopt_memoised_given_us"),
        "figure4_C2_emptied_us": fig4["hrcopt_emptied_us"], "figure4_C2_new_us": fig4["hrcopt_new_us"],
        "figure4_C2_openspiel_us": fig4.get("openspiel_us"),
        "figure4_C2_openspiel_over_memoised": fig4.get("openspiel_over_memoised"),
        "figure4_C2_openspiel_over_emptied": fig4.get("openspiel_over_emptied"),
        "figure4_C2_openspiel_over_new": fig4.get("openspiel_over_new"),
        "figure4_C2_utilities_us": fig4["hrcopt_utilities_us"], "figure4_C2_openspiel_over_utilities": fig4.get("openspiel_over_utilities"),
        "random_median_memoised_us": med("hrcopt_memoised_us", randoms), "random_median_emptied_us": med("hrcopt_emptied_us", randoms),
        "random_median_new_us": med("hrcopt_new_us", randoms), "random_median_openspiel_us": med("openspiel_us", randoms),
        "random_median_openspiel_over_emptied": med("openspiel_over_emptied", randoms),
        "random_median_openspiel_over_new": med("openspiel_over_new", randoms),
        "random_median_utilities_us": med("hrcopt_utilities_us", randoms),
        "random_median_openspiel_over_utilities": med("openspiel_over_utilities", randoms),
        "random_median_gambit_us": med("gambit_us", randoms),
        "all_openspiel_agree": all(r.get("openspiel_agrees", True) for r in rows),
        "all_gambit_agree": all(r.get("gambit_agrees", True) for r in rows),
        "load_average": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(), "timer": "process_time (CPU)",
    }
    print(json.dumps({"summary": summary, "trees": rows}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
