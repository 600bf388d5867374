"""Decision speed through the public API (not a test: the numbers depend on the machine). Run
from the repository root: ``python bench/decide.py``; it ends with one JSON line.

* three figures of the framework's own path, ``decision_function("pief", "spe").decide(
  iteration, C2, given={"human": "g"})`` on Figure 4's iteration (t_h = 20 s, t_r = 60 s):
  ``memoised_us``, as a robot meets it every turn (Sec. 5.1.2: the same iteration, so the tree
  and its solution are looked up); ``all_caches_emptied_us``, the same inputs with every cache
  of the library emptied before each call (``hrcopt.core.memo.clear_caches``: the profile
  table and the subgame's plan, the utilities f_u of the subgame's leaves and its backward
  induction from scratch; d_{M,S} solves a tree this small from the iteration, without
  building the tree: ``hrcopt.strategies.nash.small_tree_solution``); ``new_inputs_us``, Figure 4's iteration with durations t_h, t_r drawn anew at every
  call (on a 1e-6 s grid, none seen before; the task and its iteration built in the call), the
  caches as earlier calls left them; ``plain_python_us`` beside it, the same decision for the
  same new durations written as plain Python for this one tree (Table 2's G, Eq. 13's R and
  Eq. 12's U of the 9 profiles in loops, then the backward induction of the 3 x 3 tree: the
  robot's best reply to each human action, the human's best action), and ``new_over_plain``
  the ratio: these two in 21 rounds of 1,000 calls, a round of each in turn, their medians, and
  the ratio the median of the rounds' ratios (a pair of rounds a moment apart: the machine's
  speed changes within a run); ``new_iteration_us``, **new inputs** too, in the same rounds:
  the durations drawn anew at every call, the iteration for them derived from Figure 4's by
  ``Iteration.with_durations`` (no task built: a sweep over durations of one task, the core
  path any task's iterations take), and ``new_iteration_over_plain`` its ratio to plain
  Python as above; ``solve_only_us`` the backward induction alone on the
  tree in array form, its memo emptied before each call (the tree built once: **all caches
  emptied** of the solve alone);
* ``decide_us_C*``, **memoised**: one decision of a robot already set up
  (``robot(...).decide(h)``; the robot keeps each decision by human action, so this is the
  lookup a robot's every turn after the first is);
* ``setup_us_C*``, **new inputs** for C3 only: a robot for a new human model, then one
  decision: ``robot(case, durations, HumanModel(...)).decide("g")`` with a model never seen
  before at every call (C3 computes Eq. 15 from the new model and takes C1's or C2's table, those
  memoised on the task's iteration; C1 and C2 read no model, so theirs is a new robot object
  and a **memoised** decision of the shared iteration);
* ``service_decide_us``, **new inputs**: what ``POST /v1/decide`` computes for a body of
  ``bench/load_decide.py --distinct`` (a C3 decision for a human model no call had, the task
  from its parameters): ``hrcopt.tasks.decisions.decide(task, C3, given, {"human":
  ActionDistribution(p)})``.

Times are CPU time (``time.process_time``: the machine may be shared), per call, the median of
7 repetitions (and the minimum). The machine's load is printed with them.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
import timeit

import numpy as np

from hrcopt import decision_function
from hrcopt.core.memo import clear_caches
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.model import ActionDistribution
from hrcopt.metrics import C1, C2, get_metric_set
from hrcopt.strategies import SubgamePerfect
from hrcopt.tasks import get_task
from hrcopt.tasks.assembly import AssemblyTask, Durations, robot
from hrcopt.tasks.decisions import decide

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from load_decide import distinct_body  # noqa: E402 - the bodies of the service benchmark

FIG4 = Durations((20, 0, 20), (60, 0, 60))


def per_call_us(fn, number: int, repeat: int = 7) -> tuple[float, float]:
    runs = [t / number * 1e6 for t in timeit.repeat(fn, number=number, repeat=repeat, timer=time.process_time)]
    return round(statistics.median(runs), 3), round(min(runs), 3)


def fresh_models(n: int, seed: int = 7) -> list[HumanModel]:
    """``n`` distinct human models (I1, I2) on a 1e-6 grid, none of them seen before."""
    rng = np.random.default_rng(seed)
    seen: set[tuple[float, float]] = set()
    out = []
    while len(out) < n:
        i1, i2 = (round(float(x), 6) for x in rng.uniform(0.05, 0.5, size=2))
        if (i1, i2) not in seen:
            seen.add((i1, i2))
            out.append(HumanModel(i1, i2))
    return out


def fresh_durations(n: int, seed: int = 11):
    """``n`` distinct (t_h, t_r) in seconds on a 1e-6 grid (t_h in 5-40 s, t_r in 20-120 s),
    none of them Figure 4's, an iterator."""
    rng = np.random.default_rng(seed)
    seen: set[tuple[float, float]] = {(20.0, 60.0)}
    out = []
    while len(out) < n:
        th, tr = round(float(rng.uniform(5, 40)), 6), round(float(rng.uniform(20, 120)), 6)
        if (th, tr) not in seen:
            seen.add((th, tr))
            out.append((th, tr))
    return iter(out)


def plain_python(th: float, tr: float) -> tuple[str, str, float]:
    """Figure 4's decision for t_h, t_r (each action g, b / g, c lasting that long, a wait 0 s)
    under C2, in plain Python: the utilities of the 9 profiles (Table 2, Eq. 13, Eq. 12), the
    robot's reply after the human's g and the human's best action (backward induction)."""
    t = th + tr
    human = (("g", th, 1.0), ("w", 0.0, 0.0), ("b", th, -1.0))
    best_h = None
    reply_after_g = ""
    for h, dh, gh in human:
        wrong = h == "b"
        best_r = None
        for r, dr, gr in (("g", tr, -1.0 if wrong else 1.0), ("w", 0.0, 0.0), ("c", tr, 1.0 if wrong else -1.0)):
            rh = -1.0 if gh > 0 and gr == 1 and dr < dh else 1.0  # Eq. 13
            rr = -1.0 if gr > 0 and gh == 1 and dh < dr else 1.0
            uh = gh * rh * t / dh if gh != 0 else 0.0  # Eq. 12
            ur = gr * rr * t / dr if gr != 0 else 0.0
            if best_r is None or ur > best_r[2] + 1e-12:
                best_r = (r, uh, ur)
        if h == "g":
            reply_after_g = best_r[0]
        if best_h is None or best_r[1] > best_h[1] + 1e-12:
            best_h = (h, best_r[1])
    return reply_after_g, best_h[0], best_h[1]


def main() -> int:
    d = decision_function("pief", "spe")
    iteration = AssemblyTask(FIG4).iteration()
    result: dict[str, float | str | int] = {}
    for name, metrics in (("C1", C1), ("C2", C2)):
        for h in "gwb":
            d.decide(iteration, metrics, {"human": h})
    med, low = per_call_us(lambda: d.decide(iteration, C2, {"human": "g"}), 100_000)
    result["memoised_us"], result["memoised_min_us"] = med, low

    def cold():
        clear_caches()  # every cache of the library
        return d.decide(iteration.with_state(None), C2, {"human": "g"})

    result["all_caches_emptied_us"] = per_call_us(cold, 2_000)[0]
    rounds, number = 21, 1_000
    new_durations = fresh_durations(number * rounds + 1)

    def new_inputs():
        th, tr = next(new_durations)
        return d.decide(AssemblyTask(Durations((th, 0, th), (tr, 0, tr))).iteration(), C2, {"human": "g"})

    new_inputs()
    plain_durations = fresh_durations(number * rounds + 1, seed=12)

    def plain():
        return plain_python(*next(plain_durations))

    derived_durations = fresh_durations(number * rounds + 1, seed=13)

    def new_iteration():
        th, tr = next(derived_durations)
        return d.decide(iteration.with_durations(((th, 0.0, th), (tr, 0.0, tr)), th + tr, iteration.state), C2, {"human": "g"})

    new_iteration()
    for th, tr in ((20.0, 60.0), (30.5, 12.25), (7.0, 90.0)):
        task_path = d.decide(AssemblyTask(Durations((th, 0, th), (tr, 0, tr))).iteration(), C2, {"human": "g"})
        derived = d.decide(iteration.with_durations(((th, 0.0, th), (tr, 0.0, tr)), th + tr, iteration.state), C2, {"human": "g"})
        assert plain_python(th, tr)[0] == task_path.profile["robot"] and task_path == derived, (th, tr)

    def us(fn) -> float:
        return timeit.timeit(fn, number=number, timer=time.process_time) / number * 1e6

    paired = [(us(new_inputs), us(new_iteration), us(plain)) for _ in range(rounds)]
    result["new_inputs_us"] = round(statistics.median([n for n, _, _ in paired]), 3)
    result["new_iteration_us"] = round(statistics.median([i for _, i, _ in paired]), 3)
    result["plain_python_us"] = round(statistics.median([p for _, _, p in paired]), 3)
    result["new_over_plain"] = round(statistics.median([n / p for n, _, p in paired]), 2)
    result["new_iteration_over_plain"] = round(statistics.median([i / p for _, i, p in paired]), 2)
    tree = d.game(iteration, C2)

    def solve():
        tree.arrays.memo.clear()
        return SubgamePerfect().solve(tree, {"human": "g"})

    result["solve_only_us"] = per_call_us(solve, 5_000)[0]
    assert cold() == d.decide(iteration, C2, {"human": "g"}) == solve()

    durations = Durations((20, 0, 20), (60, 20, 60))
    model = HumanModel(0.6, 0.2)
    for case in ("C1", "C2", "C3"):
        agent = robot(case, durations, model if case == "C3" else None)
        result[f"decide_us_{case}"] = round(per_call_us(lambda: [agent.decide(a) for a in "gwb"], 50_000)[0] / 3, 3)
    robot("C3", durations, model).decide("g")
    number, repeat = 2_000, 7
    for case in ("C1", "C2", "C3"):
        models = iter(fresh_models(number * repeat, seed={"C1": 1, "C2": 2, "C3": 3}[case]))
        result[f"setup_us_{case}"] = per_call_us(lambda: robot(case, durations, next(models)).decide("g"), number, repeat)[0]
    task = get_task("assembly", human_times=[20, 0, 20], robot_times=[60, 20, 60])
    c3 = get_metric_set("C3", task)
    bodies = iter([distinct_body(n) for n in range(1000, 1000 + 1 + number * repeat)])

    def service() -> None:
        body = next(bodies)
        decide(task, c3, body["given"], {"human": ActionDistribution(body["humans"]["human"])})

    service()
    result["service_decide_us"] = per_call_us(service, number, repeat)[0]
    result["load_average"] = round(os.getloadavg()[0], 2)
    result["cpus"] = os.cpu_count()
    for key, value in result.items():
        print(f"{key:>20}: {value}", file=sys.stderr)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
