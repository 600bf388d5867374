"""Start-up: commands of the command line timed as whole processes (Python's start, the imports,
the work, the exit), as a user runs them. Not a test: the numbers depend on the machine. Run
from the repository root:

    python bench/startup.py [--repeat 9]

Each command runs once first, so that Python's bytecode caches exist (an installed package has
them; ``PYTHONDONTWRITEBYTECODE`` is cleared for the children) and numba's on-disk cache of
the compiled kernel too, then ``--repeat`` times; the median and the minimum wall time are
reported, and the least and the median CPU time of the child (user + sys, ``resource.getrusage``:
on a shared machine the wall time waits for other jobs, the CPU time does not), with the modules
each command leaves unloaded among pandas, matplotlib, numba, dask, fastapi and scipy. It ends
with one JSON line.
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

COMMANDS = {
    "help": ["--help"],
    "simulate": ["simulate", "--cubes", "5", "--ratio", "1", "--games", "10000"],
    "simulate_exact": ["simulate", "--cubes", "5", "--ratio", "1", "--exact"],
    "scenario_exact": ["simulate", "docs/examples/handover.toml", "--exact"],
    "decide": ["decide", "--case", "C3", "--human-action", "g", "--i1", "0.6", "--i2", "0.2"],
    "tree": ["tree", "--case", "C2"],
}
HEAVY = ("pandas", "matplotlib", "numba", "dask", "fastapi", "scipy")
PROBE = ("import runpy, sys; sys.argv = ['hrcopt'] + sys.argv[1:]\n"
         "try:\n    runpy.run_module('hrcopt.cli.main', run_name='__main__')\n"
         "except SystemExit:\n    pass\n"
         "print(' '.join(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)")


def run(args: list[str], env: dict) -> tuple[float, float]:
    """(wall, CPU) seconds of one whole process: the CPU time is the child's user + sys."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hrcopt.cli.main", *args], env=env, stdout=subprocess.DEVNULL, check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def loaded(args: list[str], env: dict) -> list[str]:
    out = subprocess.run([sys.executable, "-c", PROBE.format(heavy=HEAVY), *args], env=env, capture_output=True, text=True)
    return out.stderr.strip().splitlines()[-1].split() if out.stderr.strip() else []


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args(argv)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    result: dict = {}
    for name, command in COMMANDS.items():
        run(command, env)  # bytecode and numba caches
        runs = [run(command, env) for _ in range(args.repeat)]
        times = [wall for wall, _ in runs]
        result[f"{name}_s"] = round(statistics.median(times), 3)
        result[f"{name}_min_s"] = round(min(times), 3)
        result[f"{name}_cpu_s"] = round(statistics.median(cpu for _, cpu in runs), 3)
        result[f"{name}_cpu_min_s"] = round(min(cpu for _, cpu in runs), 3)
        result[f"{name}_loads"] = loaded(command, env)
        print(f"{'hrcopt ' + ' '.join(command):<70} median {statistics.median(times):.3f} s, min {min(times):.3f} s, "
              f"CPU least / median {result[f'{name}_cpu_min_s']:.3f} / {result[f'{name}_cpu_s']:.3f} s; "
              f"loads {', '.join(result[f'{name}_loads']) or 'none of ' + ', '.join(HEAVY)}", file=sys.stderr)
    result["load_average"] = round(os.getloadavg()[0], 2)
    result["cpus"] = os.cpu_count()
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
