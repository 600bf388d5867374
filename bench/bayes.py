"""The Bayes-adaptive robot (:mod:`hrcopt.sim.bayes_adaptive`) at H = 60 on the real puzzle
(no error on the last slot): ``hrcopt bayes --prior 2,2,2 --cubes 3 --ratios 3`` as a whole
process; one grid configuration (3 cubes, 1:3) over ``--points`` of the 65 populations of Sec.
5.4.3 in process (all 65 by default: they are solved in one set of belief layers,
:func:`~hrcopt.sim.bayes_adaptive.values_of_populations`, so a few points say little about the
65); and one population on the 12-cube puzzle; with ``--grid``, the paper's grid itself,
``hrcopt bayes --grid --cubes 2,3,4,5 --ratios 1,3,5`` (12 configurations x 65 points), as a whole
process. Not a test: the numbers depend on the machine and its load. Run from the repository root:

    python bench/bayes.py [--points 65] [--skip-12] [--grid]

Each figure is wall time and CPU time (``time.process_time``, or the child's user + system time
for the whole process), with the load average when it ran, and each is for inputs no earlier
call had with **all caches emptied**: the whole process a new one, the two in-process figures
after ``hrcopt.core.memo.clear_caches`` (what one solve shares inside itself, the belief layers
and the posterior-mean robot's plans across a configuration's populations, is the method's).
The whole process runs ``--repeat`` times as installed (the loops compiled ahead of time when
the install could, ``ahead_of_time``) alternated with as many runs whose loops numba's JIT
compiles (loaded from its disk cache; a first run compiles them): the medians and their ratio
``installed_over_jit``. It ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

from hrcopt.core.memo import clear_caches


#: a process running the command with the loops compiled by numba's JIT, not the install's ahead-of-time
#: extension (its digest made not to match: hrcopt.compiled.bind then makes numba dispatchers)
JIT = ("import sys, hrcopt.compiled as c; c.source_digest = lambda path: -1; from hrcopt.cli.main import main; "
       "sys.argv[0] = 'hrcopt'; main()")


def whole_process(args: list[str], jit: bool = False) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    subprocess.run([sys.executable, *(("-c", JIT) if jit else ("-m", "hrcopt.cli.main")), *args], check=True, capture_output=True)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3)}


def grid_configuration(points: int) -> dict:
    from hrcopt.tasks.assembly import paper_grid
    from hrcopt.tasks.assembly.bayes_grid import gain_grid

    models = paper_grid()[:: max(1, 65 // points)][:points]
    clear_caches()
    c0, w0 = time.process_time(), time.perf_counter()
    rows = gain_grid((3,), (3.0,), (0.0,), models=models)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    return {"points": len(rows), "wall_s": round(wall, 3), "cpu_s": round(cpu, 3)}


def twelve_cubes() -> dict:
    from hrcopt.humans.bayesian import DirichletHuman
    from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    clear_caches()  # the grid's count layers and quadrature rules (H = 60, K = 3) are the same
    c0, w0 = time.process_time(), time.perf_counter()
    robot = BayesAdaptiveRobot(AssemblyTask(Durations.from_ratio(3.0), 12, last_slot_errors=False), DirichletHuman((2.0, 10.0, 1.0)), 60)
    bayes, pm = robot.population_values()
    return {"wall_s": round(time.perf_counter() - w0, 3), "cpu_s": round(time.process_time() - c0, 3),
            "bayes_s": round(bayes.value, 4), "posterior_mean_s": round(pm.value, 4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=65)
    parser.add_argument("--repeat", type=int, default=5, help="whole-process runs of each kind, alternated")
    parser.add_argument("--skip-12", action="store_true")
    parser.add_argument("--grid", action="store_true", help="also the whole grid as a process (about 20 s of CPU)")
    a = parser.parse_args()
    out = {"load": os.getloadavg()[0]}
    from hrcopt.compiled import ahead_of_time
    from hrcopt.sim import bayes_kernels

    out["ahead_of_time"] = ahead_of_time(bayes_kernels)
    run = ["bayes", "--prior", "2,2,2", "--cubes", "3", "--ratios", "3"]
    for jit in (False, True):
        whole_process(["bayes", "--prior", "2,2,2", "--cubes", "2", "--ratios", "3", "--horizon", "5", "--humans", "2"], jit)  # warm caches
    runs: dict[bool, list[dict]] = {False: [], True: []}
    for _ in range(a.repeat):  # alternated, so that both see the same load
        for jit in (False, True):
            runs[jit].append(whole_process(run, jit))
    for jit, name in ((False, "bayes_3_cubes_whole_process"), (True, "bayes_3_cubes_whole_process_jit")):
        out[name] = {key: statistics.median(r[key] for r in runs[jit]) for key in ("wall_s", "cpu_s")}
        print(f"hrcopt bayes --prior 2,2,2 --cubes 3 --ratios 3 ({'numba JIT' if jit else 'as installed'}), median of {a.repeat}:",
              out[name], file=sys.stderr)
    out["installed_over_jit"] = round(out["bayes_3_cubes_whole_process"]["cpu_s"] / out["bayes_3_cubes_whole_process_jit"]["cpu_s"], 3)
    out["grid_configuration"] = grid_configuration(a.points)
    print("one grid configuration:", out["grid_configuration"], file=sys.stderr)
    if not a.skip_12:
        out["twelve_cubes"] = twelve_cubes()
        print("12 cubes:", out["twelve_cubes"], file=sys.stderr)
    if a.grid:
        out["grid_whole_process"] = whole_process(["bayes", "--grid", "--cubes", "2,3,4,5", "--ratios", "1,3,5", "--json"])
        print("hrcopt bayes --grid --cubes 2,3,4,5 --ratios 1,3,5:", out["grid_whole_process"], file=sys.stderr)
    out["load_after"] = os.getloadavg()[0]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
