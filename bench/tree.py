"""Whole-task game trees: the assembly task unrolled over d = 1..7 iterations (the human a
chance node, the robot choosing to minimise the time), built and solved by backward induction
(:mod:`hrcopt.methods.task_tree`: over the nodes' keys, each distinct subtree once, every node
given its key's value and choice), beside OpenSpiel's expectiminimax on the same tree in the
same run. Not a test: the numbers depend on the machine. Run from the repository root:

    python bench/tree.py [--openspiel-depth 6]

The puzzle: 12 cubes with corrections deferred, t_h = 15 s, t_r = 45 s (ratio 3), the human
(I1, I2) = (0.6, 0.2); nothing is forced and nothing completes within 6 iterations, so every
node has its 3 branches: (9^d - 1) / 2 + 9^d nodes, 797,161 at d = 6. The leaves after d
iterations are worth the Bellman method's optimal expected time to complete, so every d gives
the optimal expected time (printed: it must not change with d). The paper's 4-cube puzzle
(corrections immediate, completion) is measured too.

Per d: ``build_ms`` and ``solve_ms`` (CPU time, ``time.process_time``, the best of 5 runs; wall
time too), ``peak_mib`` the peak of the memory allocated while building and solving
(``tracemalloc``: numpy's arrays included). OpenSpiel (``pyspiel``, the ``bench`` extra): the
tree written as ``.efg`` text (a payoff at every leaf: minus the path's cost; not timed), then,
in a process of its own, ``load_s`` (``pyspiel.load_efg_game``) and ``solve_s``
(``open_spiel.python.algorithms.minimax.expectiminimax``), and its ``peak_mib`` (the growth of
that process's peak resident memory); its value is compared with ours. It ends with one JSON
line.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc

from hrcopt.tasks.assembly import HumanModel
from hrcopt.methods.bellman import solve_task
from hrcopt.methods.tabular import tabulate
from hrcopt.methods.task_tree import unroll
from hrcopt.tasks.assembly import AssemblyTask, Durations

MODEL = HumanModel(0.6, 0.2)
TIME = {"time_to_completion": 1.0}


def setup(cubes: int, correction: str):  # noqa: ANN201
    table = tabulate(AssemblyTask(Durations.from_ratio(3), cubes, correction))
    p = table.chance_probabilities(MODEL.action_probabilities)
    cost = table.cost(TIME)
    return table, p, cost, solve_task(table, p, cost).values


def measure(table, p, cost, terminal, d: int, repeat: int) -> dict:  # noqa: ANN001
    runs = []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        tree = unroll(table, d)
        c1, w1 = time.process_time(), time.perf_counter()
        values = tree.solve(p, cost, terminal)
        c2, w2 = time.process_time(), time.perf_counter()
        runs.append((c1 - c0, c2 - c1, w1 - w0, w2 - w1))
        del tree
    best = min(runs, key=lambda r: r[0] + r[1])
    tracemalloc.start()
    tree = unroll(table, d)
    values = tree.solve(p, cost, terminal)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    counts = tree.counts
    return {"d": d, "nodes": counts["nodes"], "leaves": counts["leaves"], "build_ms": round(1e3 * best[0], 2),
            "solve_ms": round(1e3 * best[1], 2), "total_ms": round(1e3 * (best[0] + best[1]), 2),
            "wall_total_ms": round(1e3 * (best[2] + best[3]), 2), "peak_mib": round(peak / 2**20, 1), "value": values.value,
            "_tree": tree}


def openspiel_worker(path: str) -> None:
    """In a process of its own: load the .efg file and run expectiminimax; print one JSON line."""
    import pyspiel
    from open_spiel.python.algorithms import minimax

    with open(path, encoding="utf-8") as f:
        text = f.read()
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.process_time()
    game = pyspiel.load_efg_game(text)
    t1 = time.process_time()
    value, _ = minimax.expectiminimax(game.new_initial_state(), 10**9, None, 0)
    t2 = time.process_time()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"load_s": round(t1 - t0, 3), "solve_s": round(t2 - t1, 3), "value": -value,
                      "peak_mib": round((peak - base) / 1024, 1)}))


def openspiel(tree, p, cost, terminal) -> dict:  # noqa: ANN001
    from hrcopt.interop.gambit import task_tree_efg

    text = task_tree_efg(tree, p, cost, terminal, exact=False)  # decimals: OpenSpiel reads no large fractions
    with tempfile.NamedTemporaryFile("w", suffix=".efg", delete=False, encoding="utf-8") as f:
        f.write(text)
    try:
        out = subprocess.run([sys.executable, __file__, "--openspiel-worker", f.name], capture_output=True, text=True,
                             timeout=3600)
    finally:
        os.unlink(f.name)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max-depth", type=int, default=7, help="largest d (default 7)")
    ap.add_argument("--openspiel-depth", type=int, default=6, help="OpenSpiel up to this d (default 6; 0: not at all)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--openspiel-worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.openspiel_worker:
        openspiel_worker(args.openspiel_worker)
        return 0
    try:
        import pyspiel  # noqa: F401
        have_openspiel = True
    except ImportError:
        have_openspiel = False
    rows = []
    for cubes, correction, label in ((12, "deferred", "full 3 x 3 (12 cubes, deferred)"), (4, "immediate", "paper's 4 cubes")):
        table, p, cost, values = setup(cubes, correction)
        for d in range(1, args.max_depth + 1):
            row = measure(table, p, cost, values, d, args.repeat if d < 7 else 2)
            tree = row.pop("_tree")
            row["puzzle"] = label
            row["optimal_value"] = float(values[0])
            if have_openspiel and cubes == 12 and d <= args.openspiel_depth:
                row["openspiel"] = peer = openspiel(tree, p, cost, values)
                if "solve_s" in peer:
                    row["openspiel_agrees"] = abs(peer["value"] - row["value"]) <= 1e-9 * max(1.0, abs(row["value"]))
                    row["openspiel_over_hrcopt"] = round((peer["load_s"] + peer["solve_s"]) * 1e3 / row["total_ms"], 1)
            del tree
            rows.append(row)
            peer = row.get("openspiel", {})
            extra = (f"  OpenSpiel load {peer['load_s']:.3f} s + expectiminimax {peer['solve_s']:.3f} s, peak {peer['peak_mib']} MiB "
                     f"({row['openspiel_over_hrcopt']}x), same value: {row['openspiel_agrees']}") if "solve_s" in peer else ""
            print(f"{label:<32} d={d} nodes {row['nodes']:>9,}  build {row['build_ms']:8.2f} ms + solve {row['solve_ms']:8.2f} ms "
                  f"(wall {row['wall_total_ms']:.1f} ms), peak {row['peak_mib']:6.1f} MiB, value {row['value']:.4f}{extra}",
                  file=sys.stderr)
    d6 = next(r for r in rows if r["d"] == 6 and r["nodes"] == 797_161)
    summary = {"d6_nodes": d6["nodes"], "d6_total_ms": d6["total_ms"], "d6_wall_ms": d6["wall_total_ms"],
               "d6_peak_mib": d6["peak_mib"], "d6_openspiel_s": (d6["openspiel"]["load_s"] + d6["openspiel"]["solve_s"])
               if "solve_s" in d6.get("openspiel", {}) else None,
               "d6_openspiel_peak_mib": d6.get("openspiel", {}).get("peak_mib"),
               "values_equal_optimal": all(abs(r["value"] - r["optimal_value"]) <= 1e-9 * r["optimal_value"] for r in rows),
               "load_average": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(), "timer": "process_time (CPU)"}
    print(json.dumps({"summary": summary, "rows": rows}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
