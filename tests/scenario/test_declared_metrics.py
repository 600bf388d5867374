"""Metrics declared in a scenario file ([metrics.NAME]): the welder + fitter + robot cell of
docs/examples/welding_cell.toml, run from the command line, every number checked against a Markov
chain and a value iteration written here from the file's rules, without hrcopt."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from hrcopt.cli.main import run_app
from hrcopt.errors import InvalidGameError, ScenarioError, UnknownNameError
from hrcopt.metrics import get_metric, parse_weights, stage_weights
from hrcopt.scenario import load_scenario, parse_scenario, read_document
from tests.cli.test_app import assert_one_line_error

CELL = Path(__file__).resolve().parents[2] / "docs" / "examples" / "welding_cell.toml"

# The cell as the file writes it: three parts to complete, the welder, then the fitter, then the robot.
UNITS = 3
WELDER = {"weld": (0.5, 12.0, 1), "inspect": (0.3, 4.0, 0), "wait": (0.2, 0.0, 0)}  # p, t, units done
FITTER = {"fit": (0.4, 8.0, 1), "idle": (0.5, 0.0, 0), "misfit": (0.1, 8.0, -1)}
ROBOT = {"load_near": (10.0, 1), "load_far": (13.0, 1), "wait": (0.0, 0)}


def iteration(done, w, f, r):
    """(next done, time, collision risk, close calls, human errors) of one iteration from
    ``done``: the welder's w, the fitter's f, the robot's r; it ends as soon as the frame is
    complete (the agents after the completing move do not act)."""
    (_, tw, dw), (_, tf, df), (tr, dr) = WELDER[w], FITTER[f], ROBOT[r]
    d = min(done + dw, UNITS)
    if d == UNITS:
        return d, tw, 0.0, 0.0, 0.0
    d = max(min(d + df, UNITS), 0)
    errors = 1.0 if f == "misfit" else 0.0
    if d == UNITS:
        return d, tw + tf, 0.0, 0.0, errors
    near = r == "load_near"
    risk = tr if near and w == "weld" else 0.0  # collision_risk: seconds in the zone while the welder welds
    calls = 1.0 if near and (w == "weld" or f == "fit") else 0.0  # close_calls: loads through the zone, either case
    return min(d + dr, UNITS), tw + tf + tr, risk, calls, errors


def draws():
    """Every (welder, fitter) and its probability."""
    for (w, (pw, _, _)), (f, (pf, _, _)) in itertools.product(WELDER.items(), FITTER.items()):
        yield w, f, pw * pf


def chain(robot, start=0):
    """The absorbing Markov chain over done = 0, 1, 2 of a robot ``robot(done, welder, fitter)``:
    expected time, collision risk, close calls and human errors from ``start`` ((I - P) m = r)."""
    P, r = np.zeros((UNITS, UNITS)), np.zeros((UNITS, 4))
    for d in range(UNITS):
        for w, f, p in draws():
            nxt, *values = iteration(d, w, f, robot(d, w, f))
            r[d] += p * np.array(values)
            if nxt < UNITS:
                P[d, nxt] += p
    return np.linalg.solve(np.eye(UNITS) - P, r)[start]


def plain(d, w, f):  # R = 1: the shorter load has the larger t G R / t_a (Eq. 12)
    return "load_near"


def careful(d, w, f):  # R = -1 for a load through the zone while the welder welds
    return "load_far" if w == "weld" else "load_near"


def value_iteration(eps, sweeps=1000):
    """V(done) = E over the humans' draws of min over the robot's actions of [time + eps x
    collision risk of the iteration + V(next)] (Eq. 8, gamma = 1), V(3) = 0; and the argmin
    policy by (done, welder, fitter)."""
    V = np.zeros(UNITS + 1)

    def q(d, w, f, r):
        nxt, t, risk, _, _ = iteration(d, w, f, r)
        return t + eps * risk + V[nxt]

    for _ in range(sweeps):
        V = np.append([sum(p * min(q(d, w, f, r) for r in ROBOT) for w, f, p in draws()) for d in range(UNITS)], 0.0)
    policy = {(d, w, f): min(ROBOT, key=lambda r: q(d, w, f, r)) for d in range(UNITS) for w, f, _ in draws()}
    return V, policy


def cli(capsys, *argv):
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def cli_json(capsys, *argv):
    return json.loads(cli(capsys, *argv, "--json"))


# -- simulate FILE --exact ----------------------------------------------------------------------------
def test_simulate_exact_measures_the_declared_metrics_as_the_hand_chain(capsys):
    doc = cli_json(capsys, "simulate", str(CELL), "--exact")
    assert doc["metrics"] == ["careful", "plain"]  # the file's metric set, then its [simulation] baseline
    for name, robot in (("careful", careful), ("plain", plain)):
        time, risk, calls, errors = chain(robot)
        r = doc["results"][name]
        assert r["mean"] == pytest.approx(time, abs=1e-9)
        assert r["human_errors"] == pytest.approx(errors, abs=1e-9)
        assert r["measures"] == pytest.approx({"collision_risk": risk, "close_calls": calls,
                                               "peak_exposure": 10 * hit_probability(robot)}, abs=1e-9)
    assert doc["results"]["careful"]["measures"]["collision_risk"] == 0.0  # it never loads near a weld
    assert doc["results"]["plain"]["measures"]["collision_risk"] == pytest.approx(6.105263157894737, abs=1e-9)
    (row,) = doc["comparisons"]
    assert row["time_improvement"] == pytest.approx((chain(plain)[0] - chain(careful)[0]) / chain(plain)[0] * 100, abs=1e-9)
    text = cli(capsys, "simulate", str(CELL), "--exact")
    assert "collision_risk 0.0000 s, close_calls 0.2737 moves" in text  # the declared units


def test_simulate_exact_from_any_start_state(capsys):
    for start in (1, 2):
        doc = cli_json(capsys, "simulate", str(CELL), "--exact", "--start", json.dumps({"done": start}))
        assert doc["start"] == {"done": start}
        for name, robot in (("careful", careful), ("plain", plain)):
            time, risk, calls, _ = chain(robot, start)
            r = doc["results"][name]
            assert (r["mean"], r["measures"]["collision_risk"], r["measures"]["close_calls"],
                    r["measures"]["peak_exposure"]) == pytest.approx((time, risk, calls, 10 * hit_probability(robot, start)),
                                                                      abs=1e-9)


def test_monte_carlo_intervals_cover_the_exact_values(capsys):
    doc = cli_json(capsys, "simulate", str(CELL), "--metrics", "careful,plain,C2", "--games", "4000", "--seed", "3")
    assert [(c["robot"], c["baseline"]) for c in doc["comparisons"]] == [("careful", "C2"), ("plain", "C2")]
    r = doc["results"]["plain"]
    exact = dict(zip(("mean", "collision_risk", "close_calls", "human_errors"), chain(plain)))
    for figure, value in exact.items():
        low, high = r["interval_95"][figure]
        se = r["standard_error"][figure]
        assert high - low == pytest.approx(2 * 1.959964 * se)
        assert abs((r["measures"].get(figure) if figure in r["measures"] else r[figure]) - value) < 4 * se  # 4 se: 1 in 16,000


# -- optimize FILE --weights time=1,collision_risk=0.5 ---------------------------------------------
def test_optimize_time_and_collision_risk_is_the_value_iteration(capsys):
    doc = cli_json(capsys, "optimize", str(CELL), "--weights", "time=1,collision_risk=0.5")
    assert doc["objective"] == {"time_to_completion": 1.0, "collision_risk": 0.5}
    V, policy = value_iteration(0.5)
    assert doc["expected_cost"]["optimal"] == pytest.approx(V[0], abs=1e-6)
    chosen = {(row["state"]["done"], row["observed"]["welder"], row["observed"]["fitter"]): row["action"]
              for row in doc["policy"]}
    assert chosen == {k: policy[k] for k in chosen}  # the robot's action wherever it acts
    time, risk, _, _ = chain(lambda d, w, f: policy[(d, w, f)])
    assert doc["expected_time"]["optimal"] == pytest.approx(time, abs=1e-6)
    assert doc["expected_metrics"]["optimal"]["collision_risk"] == pytest.approx(risk, abs=1e-6)
    # time alone: the robot loads near; with the risk weighed in it never loads near a weld
    V_time, _ = value_iteration(0.0)
    assert cli_json(capsys, "optimize", str(CELL))["expected_cost"]["optimal"] == pytest.approx(V_time[0], abs=1e-6)
    assert V[0] > V_time[0] and risk == 0.0
    assert doc["expected_cost"]["plain"] == pytest.approx(chain(plain)[0] + 0.5 * chain(plain)[1], abs=1e-9)


# -- what a declared metric is, and what is refused --------------------------------------------------
def test_a_declared_metric_measures_the_moves_of_each_iteration():
    from hrcopt.core.records import GameRecord, IterationRecord, Move

    s = load_scenario(CELL)

    def it(w, f, r):
        return IterationRecord((Move("welder", "human", w, WELDER[w][1], float(WELDER[w][2])),
                                Move("fitter", "human", f, FITTER[f][1], float(FITTER[f][2])),
                                Move("robot", "robot", r, ROBOT[r][0], 1.0)))

    game = GameRecord((it("weld", "fit", "load_near"), it("inspect", "fit", "load_near"), it("weld", "idle", "load_far")))
    assert get_metric("collision_risk", s)(game) == 10.0  # 10 s near the weld in the first iteration only
    assert get_metric("close_calls", s)(game) == 2.0  # near while welding, near while fitting
    assert get_metric("peak_exposure", s)(GameRecord((it("weld", "fit", "load_near"),) * 3)) == 10.0  # max, not 30
    assert get_metric("collision_risk", s)(GameRecord((it("weld", "fit", "load_near"),) * 3)) == 30.0
    assert get_metric("collision_risk", s).unit == "s" and get_metric("collision_risk", s).additive
    assert not get_metric("peak_exposure", s).additive
    with pytest.raises(UnknownNameError, match="collision_risk"):
        get_metric("collision_risk")  # the file's own: not in the catalogue


def test_a_declared_metric_is_a_term_and_takes_a_weight():
    s = load_scenario(CELL)
    careful_set = s.metric_set("careful")
    assert careful_set.weights == {"collision_risk": 1.0}
    assert careful_set.with_weights(parse_weights("collision_risk=0.5", s)).weights == {"collision_risk": 0.5}
    assert stage_weights({"time": 1, "collision_risk": 0.5}, task=s.task) == {"time_to_completion": 1.0,
                                                                              "collision_risk": 0.5}


def test_a_metric_that_is_not_a_sum_over_iterations_is_refused_as_an_objective_with_the_reason(capsys):
    code = run_app(["optimize", str(CELL), "--weights", "time=1,peak_exposure=0.5"])
    out, err = capsys.readouterr()
    assert_one_line_error(code, out, err, "peak_exposure", "not a sum over iterations", 'over_iterations = "max"',
                          "collision_risk")
    with pytest.raises(InvalidGameError, match="not a sum over iterations"):
        load_scenario(CELL).task.table.measure("peak_exposure")  # nor summed by the exact evaluator
    with pytest.raises(UnknownNameError, match="posture.*not a sum over iterations.*mean over the game's moves"):
        stage_weights({"posture": 1.0})


def _with_metric(table):
    doc = read_document(CELL)
    doc["metrics"] = {"extra": table}
    return doc


@pytest.mark.parametrize(("table", "mentions"), [
    ({"unit": "s"}, ["metrics.extra.of", "required"]),
    ({"of": "count"}, ["metrics.extra.unit", "required"]),
    ({"unit": "s", "of": "weight"}, ["metrics.extra.of", "count, duration, units"]),
    ({"unit": "s", "of": "count", "over_iterations": "mean"}, ["metrics.extra.over_iterations", "sum, max"]),
    ({"unit": "s", "of": "count", "agents": ["cobot"]}, ["metrics.extra.agents[0]", "welder, fitter, robot"]),
    ({"unit": "s", "of": "count", "cases": [{"when": [{"left": "a(welder)", "op": "==", "right": "grind"}]}]},
     ["metrics.extra.cases[0].when[0].right", "inspect, wait, weld"]),
    ({"unit": "s", "of": "count", "cases": [{"when": [{"left": "done", "op": ">", "right": 1}]}]},
     ["metrics.extra.cases[0].when[0].left", "no state term in a metric"]),
    ({"unit": "s", "of": "count", "cases": [{"when": [{"left": "quantity(t_C1)", "op": ">", "right": 1}]}]},
     ["metrics.extra.cases[0].when[0].left", "quantity(NAME) only in a reward rule"]),
])
def test_a_bad_metric_table_is_refused_naming_the_key(table, mentions):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_with_metric(table), "cell.toml")
    for m in mentions:
        assert m in str(info.value)


def test_a_metric_named_as_one_of_the_catalogue_or_unknown_in_a_term_is_refused():
    doc = read_document(CELL)
    doc["metrics"] = {"effort": doc["metrics"]["close_calls"]}
    with pytest.raises(ScenarioError, match="metrics.effort: expected a name the metric catalogue does not have"):
        parse_scenario(doc, "cell.toml")
    doc = read_document(CELL)
    del doc["metrics"]["collision_risk"]
    with pytest.raises(ScenarioError, match=r"metric_sets.careful.terms\[0\].metrics\[0\].*close_calls.*collision_risk"):
        parse_scenario(doc, "cell.toml")


def test_the_tutorials_cell_is_the_example_file():
    tutorial = CELL.parents[1] / "bring_your_own_task.md"
    block = tutorial.read_text().split("<!-- doc-test\nwrite welding_cell.toml\n-->\n```toml\n", 1)[1].split("```", 1)[0]
    assert block == CELL.read_text()


# -- a metric whose game value is its largest iteration's (over_iterations = "max") ------------------
def hit_probability(robot, start=0):
    """P(some iteration has the robot in the welding zone while the welder welds) under
    ``robot``: the chain in which such an iteration ends the game, h = P_hit + P_miss h."""
    P, hit = np.zeros((UNITS, UNITS)), np.zeros(UNITS)
    for d in range(UNITS):
        for w, f, p in draws():
            nxt, _, risk, _, _ = iteration(d, w, f, robot(d, w, f))
            if risk > 0:
                hit[d] += p
            elif nxt < UNITS:
                P[d, nxt] += p
    return np.linalg.solve(np.eye(UNITS) - P, hit)[start]


def test_simulate_reports_the_largest_iteration_metric_exactly_and_by_monte_carlo(capsys):
    # peak_exposure: the robot's 10 s in the zone while the welder welds, in one iteration: a game's is 10 if that ever
    # happens, else 0, so its expectation is 10 P(hit) (the sum, collision_risk, counts every such iteration)
    # (the exact values against the hand chain: test_simulate_exact_measures_the_declared_metrics_as_the_hand_chain)
    exact = cli_json(capsys, "simulate", str(CELL), "--exact")
    assert exact["over_iterations"] == {"collision_risk": "sum", "close_calls": "sum", "peak_exposure": "max"}
    plain_peak = exact["results"]["plain"]["measures"]["peak_exposure"]
    assert plain_peak == pytest.approx(10 * hit_probability(plain), rel=1e-9) and 0 < plain_peak < 6.105263157894737
    assert run_app(["simulate", str(CELL), "--games", "4000", "--json"]) == 0
    mc = json.loads(capsys.readouterr().out)["results"]["plain"]
    low, high = mc["interval_95"]["peak_exposure"]
    assert mc["standard_error"]["peak_exposure"] > 0 and low < plain_peak < high
    assert run_app(["simulate", str(CELL), "--exact"]) == 0
    assert f"peak_exposure (largest iteration) {plain_peak:.4f} s" in capsys.readouterr().out


BREAKS = """[scenario]
name = "breaks"
description = "a worker places two parts, resting or slipping in between; the robot waits"
order = "sequential"
iteration_time = 8
method = "pief"
strategy = "spe"
metrics = "plain"
observe = ["worker"]

[[agents]]
name = "worker"
kind = "human"
actions = [
  { name = "work", duration = 5, progress = 1, units = 1, description = "place a part" },
  { name = "rest", duration = 3, progress = 0, description = "rest" },
  { name = "slip", duration = 8, progress = 0, description = "drop the part and pick it up again" },
]

[[agents]]
name = "robot"
kind = "robot"
actions = [{ name = "wait", duration = 0, progress = 0, description = "wait" }]

[behaviour.worker]
work = 0.5
rest = 0.3
slip = 0.2

[metrics.longest_move]
unit = "s"
of = "duration"
agents = ["worker"]
over_iterations = "max"

[metrics.worker_time]
unit = "s"
of = "duration"
agents = ["worker"]

[metric_sets.plain]
terms = []

[task]
units = 2

[task.effects.worker]
work = { done = 1 }
"""


def test_the_expected_largest_iteration_of_a_small_task_by_hand(tmp_path, capsys):
    # Two works (5 s each) with rests (3 s, p 0.3) and slips (8 s, p 0.2) between them: the longest move of a game is
    # 8 s if it ever slips, else 5 s. The non-works before the second work number n with P = (n + 1) 0.5^(n + 2), each a
    # rest with probability 0.6: P(never a slip) = sum (n + 1) 0.25 0.3^n = 0.25 / 0.7^2, E = 5 + 3 (1 - 0.25 / 0.49).
    path = tmp_path / "breaks.toml"
    path.write_text(BREAKS, encoding="utf-8")
    assert run_app(["simulate", str(path), "--exact", "--json"]) == 0
    measures = json.loads(capsys.readouterr().out)["results"]["plain"]["measures"]
    assert measures["longest_move"] == pytest.approx(5 + 3 * (1 - 0.25 / 0.49), rel=1e-12)
    assert measures["worker_time"] == pytest.approx(2 * 5 + 2 * (0.6 * 3 + 0.4 * 8))  # the sum: 2 non-works expected
    assert run_app(["simulate", str(path), "--games", "20000", "--json"]) == 0
    mc = json.loads(capsys.readouterr().out)["results"]["plain"]
    low, high = mc["interval_95"]["longest_move"]
    assert low < 5 + 3 * (1 - 0.25 / 0.49) < high and high - low < 0.1
