"""The garbage collector's pauses in a ``/v1/decide`` worker (not a test: the numbers depend on the
machine). Run from the repository root: ``python bench/collector.py``; it ends with one JSON line.

A child process builds the service's application, then answers ``--requests`` bodies of
``bench/load_decide.py --distinct`` (every one a new C3 decision) through the path a worker
takes for a valid body (validation, decision, JSON), in-process, without HTTP. It does so twice:
with Python's default collector and after
:func:`hrcopt.service.workers.settle_collector`, what ``hrcopt serve`` calls in each server
process before it serves. Printed per generation: the collections, their total and their
longest pause (ms); and the microseconds per request. A collection stops the worker, and every
request waiting on it waits that long.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import gc, json, sys, tempfile, time
sys.path.insert(0, "bench")
from load_decide import distinct_body
from hrcopt.service.app import create_app
from hrcopt.service.workers import settle_collector

requests, settled = int(sys.argv[1]), sys.argv[2] == "settled"
with tempfile.TemporaryDirectory() as tmp:
    app = create_app(f"{tmp}/study.db")
    answer = next(m.kwargs["answer"] for m in app.user_middleware if "answer" in m.kwargs)
    if settled:
        settle_collector()
    pauses = {0: [], 1: [], 2: []}
    started = [0.0]

    def watch(phase, info):
        if phase == "start":
            started[0] = time.perf_counter()
        else:
            pauses[info["generation"]].append(time.perf_counter() - started[0])

    gc.callbacks.append(watch)
    bodies = [json.dumps(distinct_body(n)).encode() for n in range(requests)]
    t = time.perf_counter()
    for body in bodies:
        assert answer(body) is not None
    elapsed = time.perf_counter() - t
    gc.callbacks.remove(watch)
print(json.dumps({"us_per_request": round(elapsed / requests * 1e6, 1),
                  **{f"gen{g}": [len(p), round(sum(p) * 1e3, 1), round(max(p, default=0.0) * 1e3, 1)]
                     for g, p in pauses.items()}}))
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--requests", type=int, default=60_000, help="distinct decisions (default 60000)")
    args = parser.parse_args(argv)
    result: dict[str, object] = {"requests": args.requests}
    for mode in ("default", "settled"):
        out = subprocess.run([sys.executable, "-c", CHILD, str(args.requests), mode], capture_output=True, text=True,
                             check=True)
        figures = json.loads(out.stdout)
        for key, value in figures.items():
            result[f"{mode}_{key}"] = value
        gens = ", ".join(f"gen {g}: {n} collections, {total} ms in all, longest {worst} ms"
                         for g, (n, total, worst) in ((g, figures[f"gen{g}"]) for g in range(3)))
        print(f"{mode:>8}: {figures['us_per_request']} us per request; {gens}", file=sys.stderr)
    result["load_average"] = round(os.getloadavg()[0], 2)
    result["cpus"] = os.cpu_count()
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
