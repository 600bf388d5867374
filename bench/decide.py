"""Decision speed of the assembly robot through the public API (issue 2's target: < 20 us per
decision in-process). Two figures:

* ``decide_us``: one decision by a robot already set up for its task and case (the per-turn
  cost in a session: the iteration is the same every turn, Sec. 5.1.2);
* ``setup_us``: building a robot from scratch (utility profile, PIEF tree, backward induction
  for the three human actions; for C3 also the C1 and C2 tables and Eq. 15), then one decision:
  the cost when the human model changes every turn (an adaptive robot).

Run from the repository root: ``python bench/decide.py``; it ends with one JSON line.
"""

from __future__ import annotations

import json
import timeit

from hrcopt.humans import HumanModel
from hrcopt.tasks.assembly import Durations, robot


def per_call_us(stmt, number: int) -> float:
    return min(timeit.repeat(stmt, number=number, repeat=5)) / number * 1e6


def main() -> None:
    durations = Durations((20, 0, 20), (60, 20, 60))
    model = HumanModel(0.6, 0.2)
    agents = {case: robot(case, durations, model if case == "C3" else None) for case in ("C1", "C2", "C3")}
    actions = ("g", "w", "b")
    result = {}
    for case, agent in agents.items():
        agent.decide("g")
        result[f"decide_us_{case}"] = round(per_call_us(lambda: [agent.decide(a) for a in actions], 20_000) / 3, 3)
    result["setup_us_C2"] = round(per_call_us(lambda: robot("C2", durations).decide("g"), 200), 1)
    result["setup_us_C3"] = round(per_call_us(lambda: robot("C3", durations, model).decide("g"), 200), 1)
    result["decide_us"] = max(result[f"decide_us_{c}"] for c in agents)
    for key, value in result.items():
        print(f"{key:>14}: {value} us")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
