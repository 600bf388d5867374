"""Benchmark of the simulation engine: run from the repository root in the installed
environment, ``python bench/sweep.py``. Not a test: the numbers depend on the machine.

Measures
* ``sweep_s``: the whole paper sweep, 24 configurations x 65 points x 10,000 paired games,
  in this process, best of ``--repeat`` warm runs: **memoised** set-up (the same inputs again:
  the 390 C3 robots, their reaction tables and the tables looked up), the games played anew;
  ``sweep_cold_s`` the first run (loading or compiling the numba kernel, building the robots);
  ``sweep_emptied_s`` best of ``--repeat`` runs with **all caches emptied** before each
  (``hrcopt.core.memo.clear_caches``; the numba kernel stays loaded);
* ``exact_s``: the exact evaluation of the same grid, best warm run: **memoised** (the same
  grid again: the closed form's error ratios, the reaction tables' slots, the robots and the
  tables looked up); ``exact_cold_s`` its first run (after the sweep: robots and tables built);
  ``exact_emptied_s`` best of ``--repeat`` runs with **all caches emptied** before each;
* ``loop_s_per_config``: the plain per-game Python loop through the core turn loop
  (``reference_games``: the C3 and C1 robots, paired) on one configuration (4 cubes, 1:5,
  65 points), timed on ``--loop-games`` games per point and scaled to 10,000 (its cost is
  linear in the games: each game is an independent loop);
* ``speedup_vs_loop``: loop_s_per_config / (sweep_s / 24);
* ``peak_mib``: the process's peak resident memory.
It ends by printing one JSON line with these figures.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--games", type=int, default=10_000, help="paired games per point (default 10000)")
    parser.add_argument("--repeat", type=int, default=3, help="warm repetitions (default 3)")
    parser.add_argument("--threads", type=int, default=None, help="threads of the in-process sweep (default: CPUs + 1)")
    parser.add_argument("--loop-games", type=int, default=500, help="games per point for the per-game loop timing")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    from hrcopt.tasks.assembly import paper_grid
    from hrcopt.sim.engine import reference_games
    from hrcopt.tasks.assembly.points import point_seed
    from hrcopt.tasks.assembly.sweep import Configuration, paper_configurations, run_sweep
    from hrcopt.tasks.assembly import AssemblyTask, robot
    from hrcopt.core.memo import clear_caches

    import_s = time.perf_counter() - start
    configs = paper_configurations()

    def timed(fn):
        t = time.perf_counter()
        out = fn()
        return time.perf_counter() - t, out

    cold_sweep, result = timed(lambda: run_sweep(configs, games=args.games, seed=1, threads=args.threads, progress=False))
    warm = [timed(lambda: run_sweep(configs, games=args.games, seed=1, threads=args.threads, progress=False))[0]
            for _ in range(args.repeat)]
    cold_exact, _ = timed(lambda: run_sweep(configs, exact=True, progress=False))
    warm_exact = [timed(lambda: run_sweep(configs, exact=True, progress=False))[0] for _ in range(args.repeat)]

    def emptied(fn) -> float:  # noqa: ANN001
        clear_caches()
        return timed(fn)[0]

    emptied_sweep = [emptied(lambda: run_sweep(configs, games=args.games, seed=1, threads=args.threads, progress=False))
                     for _ in range(args.repeat)]
    emptied_exact = [emptied(lambda: run_sweep(configs, exact=True, progress=False)) for _ in range(args.repeat)]

    config = Configuration.from_ratio(4, 5)
    models = paper_grid()
    task = AssemblyTask(config.durations, 4)

    def loop() -> None:
        for k, m in enumerate(models):
            robots = [robot("C3", config.durations, m).framework, robot("C1", config.durations).framework]
            reference_games(task, robots, {"human": m}, args.loop_games, point_seed(1, 4, config.durations, k))

    loop_s, _ = timed(loop)
    loop_per_config = loop_s * args.games / args.loop_games
    sweep_s = min(warm)
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB

    top = max(p.time_improvement for p in result.find(4, 5))
    print(f"imports {import_s:.2f} s", file=sys.stderr)
    print(f"paper sweep ({len(configs)} configurations x {len(models)} points x {args.games} paired games): "
          f"cold {cold_sweep:.2f} s, warm (memoised) {', '.join(f'{w:.2f}' for w in warm)} s (median {statistics.median(warm):.2f}), "
          f"all caches emptied {', '.join(f'{w:.2f}' for w in emptied_sweep)} s", file=sys.stderr)
    print(f"exact grid: cold {cold_exact:.4f} s, warm (memoised) {', '.join(f'{w:.4f}' for w in warm_exact)} s, "
          f"all caches emptied {', '.join(f'{w:.4f}' for w in emptied_exact)} s", file=sys.stderr)
    print(f"per-game loop, 4 cubes 1:5: {loop_s:.1f} s for {args.loop_games} games per point, "
          f"{loop_per_config:.0f} s per configuration at {args.games}", file=sys.stderr)
    print(f"max time improvement, 4 cubes 1:5: {top:.2f} %", file=sys.stderr)
    sys.stderr.flush()
    print(json.dumps({
        "sweep_s": round(sweep_s, 3), "sweep_median_s": round(statistics.median(warm), 3), "exact_s": round(min(warm_exact), 4),
        "loop_s_per_config": round(loop_per_config, 1), "speedup_vs_loop": round(loop_per_config / (sweep_s / len(configs)), 1),
        "peak_mib": round(peak_mib, 1), "sweep_cold_s": round(cold_sweep, 3), "exact_cold_s": round(cold_exact, 4),
        "sweep_emptied_s": round(min(emptied_sweep), 3), "exact_emptied_s": round(min(emptied_exact), 4),
        "warm": True, "load_average": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
    }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
