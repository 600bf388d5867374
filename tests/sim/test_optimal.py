"""The optimal robot (the Bellman method over the task, Eq. 8) against a brute force over every
deterministic policy, against the paper's robots on the whole grid, and on its own theory
(Wald's identity, the certificate of optimality)."""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import HrcoptError, InvalidDurationError, InvalidGameError, UnknownNameError
from hrcopt.tasks.assembly import HUMAN_ACTIONS, HumanModel, paper_grid
from hrcopt.tasks.assembly.compare import compare_config, headline
from hrcopt.sim.exact import evaluate
from hrcopt.sim.optimal import OptimalRobot, objective_weights, optimal_robot
from hrcopt.tasks.assembly.optimal import optimal_assembly_policy
from hrcopt.tasks.assembly.points import PAPER_CUBES, PAPER_RATIOS, assembly_table, case_policy, exact_batch, exact_error_ratio, exact_time, simulate_point
from hrcopt.tasks.assembly import ROBOT_ACTIONS, AssemblyTask, Board, Durations
from hrcopt.tasks.assembly.simulation import ReactionPolicy


@dataclass(frozen=True)
class Solved:
    """The optimum of the assembly task as the tests read it."""

    policy: ReactionPolicy
    robot: OptimalRobot

    @property
    def table(self) -> np.ndarray:
        return np.asarray(self.policy.table, dtype=np.int64)

    @property
    def expected_cost(self) -> float:
        return self.robot.expected_cost

    @property
    def residual(self) -> float:
        return self.robot.residual

    def reaction(self, placed: int, wrong: bool, human: str) -> str:
        return ROBOT_ACTIONS[int(self.policy.table[placed, int(wrong), HUMAN_ACTIONS.index(human)])]

    def cost_to_go(self, placed: int, wrong: bool) -> float:
        board = self.robot.table.task.board(placed, wrong)
        return float(self.robot.plan.values[self.robot.table.index[board]])


def solve(cubes: int, durations: Durations, model: HumanModel, weights=None, correction: str = "immediate") -> Solved:  # noqa: ANN001
    return Solved(*optimal_assembly_policy(cubes, durations, model, weights, correction))


def expected(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy, metric: str,
             correction: str = "immediate") -> float:
    """The exact expected total of ``metric`` under a reaction table."""
    table = assembly_table(cubes, durations, correction)
    result = evaluate(table, table.chance_probabilities(model.action_probabilities), policy.slots(table), (metric,))
    return result.measures[metric]


# ---------------------------------------------------------------------------------------------
# brute force: every deterministic state-dependent policy, evaluated independently of the MDP
# builder (Board's rules and the durations, one linear system per policy, batched).


def _brute_force(cubes: int, durations: Durations, model: HumanModel, weights: dict[str, float], correction: str):
    p = dict(zip(HUMAN_ACTIONS, model.as_array()))
    live = [(placed, wrong) for placed in range(cubes) for wrong in (False, True)]
    index = {s: k for k, s in enumerate(live)}
    done = len(live)

    def cost(h: str, r: str | None) -> float:
        time = durations.human_time(h) + (durations.robot_time(r) if r is not None else 0.0)
        return weights.get("time", 0.0) * time + weights.get("errors", 0.0) * (h == "b")

    fixed_p = np.zeros((len(live), done + 1))
    fixed_c = np.zeros(len(live))
    points = []  # (state, h, [(next, cost) for each allowed robot action], allowed actions)
    for s, (placed, wrong) in enumerate(live):
        task = AssemblyTask(durations, cubes, "deferred")
        board = Board(task, placed, wrong)
        for h in HUMAN_ACTIONS:
            after = board.apply(0, h)
            if after.complete:
                fixed_p[s, done] += p[h]
                fixed_c[s] += p[h] * cost(h, None)
                continue
            if correction == "immediate" and (wrong or h == "b"):
                allowed = ["c"]
            else:
                allowed = list(ROBOT_ACTIONS)
            options = []
            for r in allowed:
                final = after.apply(1, r)
                options.append((done if final.complete else index[(final.placed, final.wrong)], cost(h, r)))
            points.append((s, h, options, allowed))
    choices = np.array(list(itertools.product(*[range(len(pt[2])) for pt in points])), dtype=np.int64)
    n = choices.shape[0]
    P = np.broadcast_to(fixed_p, (n, *fixed_p.shape)).copy()
    c = np.broadcast_to(fixed_c, (n, len(live))).copy()
    for k, (s, h, options, _) in enumerate(points):
        nxt = np.array([o[0] for o in options])[choices[:, k]]
        cst = np.array([o[1] for o in options])[choices[:, k]]
        np.add.at(P, (np.arange(n), s, nxt), p[h])
        c[:, s] += p[h] * cst
    A = np.eye(len(live))[None] - P[:, :, :done]
    det = np.linalg.det(A)
    proper = np.abs(det) > 1e-10
    values = np.full((n, len(live)), np.inf)
    values[proper] = np.linalg.solve(A[proper], c[proper][..., None])[..., 0]
    return values, points, choices


CASES = [
    (1, 1.0, 0.0, HumanModel(0.5, 0.3)),
    (2, 1.0, 0.0, HumanModel(0.5, 0.3)),
    (2, 3.0, 0.0, HumanModel(0.1, 0.0)),
    (2, 3.0, 15.0, HumanModel(0.6, 0.2)),
    (2, 5.0, 0.0, HumanModel(0.0, 1.0)),
    (2, 2.0, 15.0, HumanModel(1.0, 0.0)),
    (2, 1.5, 15.0, HumanModel(0.2, 0.4)),
]
WEIGHTS = [({"time": 1.0}, {"time_to_completion": 1.0}), ({"errors": 1.0}, {"number_of_human_errors": 1.0}),
           ({"time": 1 / 30, "errors": 1.0}, {"time_to_completion": 1 / 30, "number_of_human_errors": 1.0})]


@pytest.mark.parametrize("cubes,ratio,pass_time,model", CASES)
@pytest.mark.parametrize("correction", ["immediate", "deferred"])
def test_solver_matches_brute_force_over_every_deterministic_policy(cubes, ratio, pass_time, model, correction):
    durations = Durations.from_ratio(ratio).with_passes(human=pass_time)
    for weights, objective in WEIGHTS:
        values, points, choices = _brute_force(cubes, durations, model, weights, correction)
        solution = solve(cubes, durations, model, objective, correction=correction)
        # the optimum from the empty board, and from every state the task's play reaches
        # (over policies proper everywhere)
        assert solution.expected_cost == pytest.approx(values[:, 0].min(), rel=1e-9, abs=1e-9)
        everywhere = np.isfinite(values).all(axis=1)
        best = values[everywhere].min(axis=0)
        for k, (placed, wrong) in enumerate((p, w) for p in range(cubes) for w in (False, True)):
            if AssemblyTask(durations, cubes, correction).board(placed, wrong) in solution.robot.table.index:
                assert solution.cost_to_go(placed, wrong) == pytest.approx(best[k], rel=1e-9, abs=1e-9)
        # the solver's own policy is one of the brute-force optima
        mine = []
        for s, h, _, allowed in points:
            placed, wrong = s // 2, s % 2
            mine.append(allowed.index(solution.reaction(placed, bool(wrong), h)))
        k = int(np.flatnonzero((choices == np.array(mine)).all(axis=1))[0])
        assert values[k, 0] == pytest.approx(values[:, 0].min(), rel=1e-9, abs=1e-9)
        assert solution.residual <= 1e-8


# ---------------------------------------------------------------------------------------------
# against the paper's robots on the whole grid


@pytest.mark.parametrize("pass_time", [0.0, 15.0])
def test_optimum_never_worse_than_c1_c2_c3_on_the_whole_grid_and_equal_where_tables_agree(pass_time):
    models = list(paper_grid())
    for cubes in PAPER_CUBES:
        for ratio in PAPER_RATIOS:
            durations = Durations.from_ratio(ratio).with_passes(human=pass_time)
            sols = [solve(cubes, durations, m) for m in models]
            n = len(models)
            first = exact_batch([cubes] * n, [durations] * n, models, [s.policy for s in sols],
                                [case_policy("C3", cubes, durations, m) for m in models], tol=1.0)
            c1 = case_policy("C1", cubes, durations)
            c2 = case_policy("C2", cubes, durations)
            second = exact_batch([cubes] * n, [durations] * n, models, [c1] * n, [c2] * n, tol=1.0)
            for i, m in enumerate(models):
                opt, c3 = first[i].c3_mean, first[i].c1_mean
                # the solver's value is the exact evaluator's value of its policy
                assert sols[i].expected_cost == pytest.approx(opt, rel=1e-9)
                for other in (c3, second[i].c3_mean, second[i].c1_mean):
                    assert opt <= other * (1 + 1e-9), (cubes, ratio, m)
                for case, value in (("C1", second[i].c3_mean), ("C2", second[i].c1_mean), ("C3", c3)):
                    table = np.asarray(case_policy(case, cubes, durations, m).table, dtype=np.int64)
                    if np.array_equal(sols[i].table[:, 0, :], table[:, 0, :]):
                        assert opt == pytest.approx(value, rel=1e-9)


def test_optimum_beats_c3_by_waiting_when_passes_are_free():
    """0 s passes, 1:5, 2 cubes, I1 = 0.1, I2 = 0.9: C3 (= C2) sends the slow robot after each
    human pass; the optimum waits (a pass costs nothing) until the human has placed both cubes:
    2 * 15 s = 30 s against C3's 138 s."""
    d = Durations.from_ratio(5)
    m = HumanModel(0.1, 0.9)
    sol = solve(2, d, m)
    assert sol.expected_cost == pytest.approx(30.0)
    assert exact_time(2, d, m, case_policy("C3", 2, d, m))[0] == pytest.approx(138.0)
    assert {row["action"] for row in sol.robot.decision_points() if row["observed"]["human"] != "b"} == {"w"}


def test_pass_time_changes_the_optimum():
    """With 15 s passes the waits cost the human's turn: the optimum for the same human lets
    the robot place a cube after a pass."""
    d = Durations.from_ratio(5).with_passes(human=15)
    sol = solve(3, d, HumanModel(0.1, 0.9))
    assert sol.reaction(0, False, "w") == "g"
    assert solve(3, Durations.from_ratio(5), HumanModel(0.1, 0.9)).reaction(0, False, "w") == "w"


def test_where_the_optimum_differs_from_c3_on_the_grid():
    """Measured facts behind the headline (docs/optimal.md), on one configuration: with
    immediate corrections the optimum is stationary, one of C1 (g g c), C2 (w g c) or "wait
    unless the human errs" (w w c), C3 never picks the worse of C1 and C2, and the whole gap
    is where w w c wins. With deferred corrections the optimum depends on the state."""
    for pass_time in (0.0, 15.0):
        rows = compare_config(4, 3.0, pass_time, error_ratio=False)
        for r in rows:
            first = "".join(ROBOT_ACTIONS[x] for x in np.asarray(r.policy.table)[0, 0])
            # a reaction to an action the human never takes plays no game: any table then fits
            fits = {t for t in ("ggc", "wgc", "wwc")
                    if all(a == b or p == 0 for a, b, p in zip(first, t, (r.i1, r.i2, r.i3)))}
            assert not r.state_dependent
            assert fits
            assert r.time["C3"] <= min(r.time["C1"], r.time["C2"]) * (1 + 1e-12)
            assert (r.gap > 1e-9) == (fits == {"wwc"})
    deferred = compare_config(4, 3.0, 15.0, correction="deferred", error_ratio=False)
    assert any(r.state_dependent for r in deferred)
    assert all(r.gap >= -1e-9 for r in deferred)


def test_optimal_policy_in_the_monte_carlo_engine_agrees_with_its_exact_value():
    d = Durations.from_ratio(3).with_passes(human=15)
    m = HumanModel(0.5, 0.3)
    sol = solve(4, d, m)
    point = simulate_point(4, d, m, games=4000, seed=3, policy=sol.policy)
    mean, std = exact_time(4, d, m, sol.policy)
    assert point.c3_mean == pytest.approx(mean, abs=4 * std / np.sqrt(4000))


def test_no_policy_wins_by_leaving_an_error_in_place():
    """Errors only, a human who never errs: every proper policy costs 0 errors; the solver
    still returns one that completes the puzzle (ties go to the fewest iterations), also with
    deferred corrections, and with a human who only passes."""
    for m in (HumanModel(0.6, 0.4), HumanModel(0.0, 1.0), HumanModel(0.2, 0.1)):
        for correction in ("immediate", "deferred"):
            d = Durations.from_ratio(2)
            sol = solve(3, d, m, {"human_errors": 1.0}, correction=correction)
            mean, _ = exact_time(3, d, m, sol.policy)  # raises if the policy never completes
            assert np.isfinite(mean)
            assert sol.reaction(2, True, "w") == "c" or correction == "deferred"


def test_deferred_corrections_are_never_worse_and_a_wrong_cube_goes_before_completion():
    d = Durations.from_ratio(1)
    m = HumanModel(0.0, 0.1)
    now = solve(3, d, m)
    later = solve(3, d, m, correction="deferred")
    assert later.expected_cost <= now.expected_cost
    # under Board's rules the last cube cannot be placed over a wrong one: at N-1 the robot corrects
    assert later.reaction(2, True, "g") == "c" and later.reaction(2, True, "w") == "c"


def test_weights_move_the_optimum_towards_fewer_errors():
    d = Durations.from_ratio(5)
    m = HumanModel(0.5, 0.3)
    fast = solve(4, d, m)
    careful = solve(4, d, m, {"time_to_completion": 0.005, "number_of_human_errors": 1.0})  # 200 s for an error
    errors = "number_of_human_errors"
    assert expected(4, d, m, careful.policy, errors) < expected(4, d, m, fast.policy, errors)
    assert exact_time(4, d, m, careful.policy)[0] >= fast.expected_cost


def test_an_objective_weight_outside_eq7s_range_is_refused_by_the_api_and_the_command_line(capsys):
    """Eq. 7's weights are between 0 and 1 (Sec. 4.2): the Python API's objective refuses an error
    worth 200 s written as 200, as --weights does, with the same message; written as its ratio
    (time=0.005, errors=1) it is the same optimum as a solver given the unscaled costs would find."""
    from hrcopt.cli.main import run_app
    from hrcopt.errors import InvalidProbabilityError

    d, m = Durations.from_ratio(5), HumanModel(0.5, 0.3)
    message = r"weight eps of .*metric 'human_errors' must be in \[0, 1\] \(Eq. 7\), got '?200'?"
    with pytest.raises(InvalidProbabilityError, match=message):
        optimal_robot(AssemblyTask(d, 4), {"time": 1, "human_errors": 200}, {"human": m})
    assert run_app(["optimize", "--cubes", "4", "--ratio", "5", "--i1", "0.5", "--i2", "0.3", "--weights",
                    "time=1,human_errors=200"]) == 2
    assert re.search(message, capsys.readouterr().err)
    careful = solve(4, d, m, objective_weights({"time": 0.005, "human_errors": 1}))
    errors = "number_of_human_errors"
    assert expected(4, d, m, careful.policy, errors) == pytest.approx(expected(4, d, m, case_policy("C1", 4, d, m), errors),
                                                                    abs=1e-12)  # C1's 0.6655 (docs/optimal.md)


# ---------------------------------------------------------------------------------------------
# the unbiased error metric and the bias of Eq. 17


def test_expected_errors_obey_wald_identity_and_eq17_moves_when_nothing_changes():
    """E[N_he] = I3 * E[N_ha] under any policy; Eq. 17 of C1 against itself is not 0."""
    d = Durations.from_ratio(1)
    m = HumanModel(0.0, 0.1)
    e = expected(2, d, m, case_policy("C1", 2, d), "number_of_human_errors")
    row = [r for r in compare_config(2, 1.0, 0.0, [m])][0]
    assert row.optimal_is_c3 and row.c3_choice == "C1"
    assert row.errors["C3"] == pytest.approx(row.errors["C1"]) == pytest.approx(e)
    assert row.row()["error_reduction_C3_pct"] == pytest.approx(0.0)
    ratio = exact_error_ratio(2, d, m, case_policy("C1", 2, d))
    assert row.eq17("C1") == pytest.approx((m.i3 - ratio) / m.i3 * 100)
    assert 6.0 < row.eq17("C1") < 8.5  # Table S2 lists 7.09 % for this point, where C3 = C1


@settings(max_examples=25, deadline=None)
@given(i1=st.integers(0, 10), i2=st.integers(0, 10), cubes=st.integers(1, 4), ratio=st.sampled_from([1.0, 2.0, 5.0]))
def test_errors_are_i3_times_human_actions_for_the_optimum(i1, i2, cubes, ratio):
    if i1 + i2 == 0 or i1 + i2 > 10:
        return
    m = HumanModel(i1 / 10, i2 / 10)
    d = Durations.from_ratio(ratio).with_passes(human=15)
    sol = solve(cubes, d, m)
    errors = expected(cubes, d, m, sol.policy, "number_of_human_errors")
    # "effort" counts the human's g and b: by Wald, E[effort] = (I1 + I3) E[N_ha], E[N_he] = I3 E[N_ha]
    effort = expected(cubes, d, m, sol.policy, "effort")
    if m.i1 + m.i3 > 0:
        assert errors == pytest.approx(effort * m.i3 / (m.i1 + m.i3), rel=1e-9, abs=1e-12)
    else:
        assert errors == 0


def test_headline_reports_largest_and_mean_gap():
    rows = compare_config(2, 5.0, 0.0, error_ratio=False)
    (h,) = headline(rows)
    assert h.largest_gap == pytest.approx(max(r.gap for r in rows))
    assert h.mean_gap == pytest.approx(np.mean([r.gap for r in rows]))
    assert h.worst.gap == h.largest_gap and h.points == 65


# ---------------------------------------------------------------------------------------------
# bad input


def test_bad_input_raises_our_errors():
    d = Durations.from_ratio(2)
    m = HumanModel(0.5, 0.3)
    with pytest.raises(InvalidGameError, match="cubes"):
        solve(0, d, m)
    with pytest.raises(UnknownNameError, match="posture"):
        objective_weights({"posture": 1.0})
    with pytest.raises(UnknownNameError, match="unknown metric"):
        objective_weights({"speed": 1.0})
    with pytest.raises(InvalidGameError, match="> 0"):
        objective_weights({"time": 0.0})
    with pytest.raises(InvalidGameError, match="'C1' names no metric"):
        objective_weights("C1")
    with pytest.raises(InvalidDurationError, match="pass time"):
        d.with_passes(human=-1)
    with pytest.raises(UnknownNameError, match="correction"):
        solve(2, d, m, correction="never")
    with pytest.raises(InvalidGameError, match="model for 'human'"):
        optimal_robot(AssemblyTask(d, 3))
    assert issubclass(InvalidGameError, HrcoptError)


# ---------------------------------------------------------------------------------------------
# the command line


def test_cli_optimize_json_has_the_policy_and_the_exact_times():
    from tests.conftest import cli_json

    doc = cli_json("optimize", "--cubes", "4", "--ratio", "5", "--i1", "0.5", "--i2", "0.3")
    assert set(doc["expected_time"]) >= {"C1", "C3", "optimal"}
    assert doc["expected_time"]["C3"] == pytest.approx(240.0)
    assert doc["expected_time"]["optimal"] == pytest.approx(204.0)
    assert doc["expected_time"]["optimal"] <= min(doc["expected_time"].values()) + 1e-9
    rows = doc["policy"]
    assert all({"cubes_placed", "human_action", "robot_action"} <= set(r) for r in rows)
    assert {(r["cubes_placed"], r["human_action"]) for r in rows} == {
        (p, h) for p in range(4) for h in "gwb" if not (p == 3 and h == "g")}
    assert all(r["robot_action"] == ("c" if r["human_action"] == "b" else "w") for r in rows)
    with_passes = cli_json("optimize", "--cubes", "4", "--ratio", "5", "--i1", "0.5", "--i2", "0.3",
                           "--human-pass-time", "15")
    assert with_passes["human_time"] == [15.0, 15.0, 15.0]
    assert with_passes["expected_time"]["optimal"] > doc["expected_time"]["optimal"]


def test_cli_optimize_text_and_bad_input(cli):
    from tests.conftest import run_cli

    out = cli("optimize", "--cubes", "2", "--ratio", "3", "--i1", "0.6", "--i2", "0.3", "--weights",
              "human_errors=1,time=0.1").stdout
    assert "optimal policy" in out and "gap C3 -> optimum" in out
    for args, message in ((["--i1", "0.9", "--i2", "0.3"], "I1 + I2"), (["--i1", "0.5", "--i2", "0.3", "--weights", "speed=1"], "unknown metric"),
                          (["--i1", "0.5", "--i2", "0.3", "--human-pass-time", "-3"], "pass time"),
                          (["--i1", "0.5", "--i2", "0.3", "--correction", "later"], "correction")):
        result = run_cli("optimize", "--cubes", "3", "--ratio", "2", *args)
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_cli_compare_writes_tables_figures_and_headline(tmp_path):
    import json

    from tests.conftest import run_cli

    out = tmp_path / "cmp"
    result = run_cli("compare", "--out", str(out), "--cubes", "2", "--ratios", "5", "--games", "40")
    assert result.returncode == 0, result.stderr
    assert "largest gap C3 -> optimum 78.26 %" in result.stdout
    doc = json.loads((out / "headline.json").read_text())
    assert [g["human_pass_time"] for g in doc["gaps"]] == [0.0, 15.0]
    assert doc["gaps"][1]["largest_gap_pct"] == pytest.approx(44.444, abs=1e-3)
    for name in ("comparison.csv", "gaps_by_configuration.csv", "adaptive.csv", "gaps_pass0s.png", "gaps_pass15s.png"):
        assert (out / name).exists(), name
    import pandas as pd

    frame = pd.read_csv(out / "comparison.csv")
    assert len(frame) == 130 and (frame["gap_C3_optimal_pct"] >= -1e-9).all()
    assert len(pd.read_csv(out / "adaptive.csv")) == 130
    bad = run_cli("compare", "--out", str(out), "--ratios", "x")
    assert bad.returncode == 2 and "--ratios" in bad.stderr


@settings(max_examples=40, deadline=None)
@given(i1=st.integers(0, 10), i2=st.integers(0, 10), cubes=st.integers(1, 5), ratio=st.sampled_from([1.0, 1.5, 3.0, 5.0]),
       pass_time=st.sampled_from([0.0, 15.0]), eps_time=st.sampled_from([0.0, 1 / 30, 1.0]), eps_err=st.sampled_from([0.0, 1.0]),
       correction=st.sampled_from(["immediate", "deferred"]))
def test_any_objective_is_certified_and_beats_the_papers_robots(i1, i2, cubes, ratio, pass_time, eps_time, eps_err, correction):
    if i1 + i2 == 0 or i1 + i2 > 10 or eps_time + eps_err == 0:
        return
    m = HumanModel(i1 / 10, i2 / 10)
    d = Durations.from_ratio(ratio).with_passes(human=pass_time)
    objective = {"time": eps_time, "human_errors": eps_err}
    sol = solve(cubes, d, m, objective, correction=correction)
    assert sol.residual <= 1e-8
    for case in ("C1", "C2", "C3"):
        policy = case_policy(case, cubes, d, m)
        cost = eps_time * expected(cubes, d, m, policy, "time_to_completion", correction) + \
            eps_err * expected(cubes, d, m, policy, "number_of_human_errors", correction)
        assert sol.expected_cost <= cost * (1 + 1e-9) + 1e-12
    assert np.isfinite(exact_time(cubes, d, m, sol.policy)[0])  # it completes the puzzle
