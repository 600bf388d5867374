"""Fitting a study: the turns of a database (web and robot-loop sessions), of a CSV for any
task, which turns count, and recovery: a simulated study's population and participants lie in
the fitted intervals at the stated rate (the slow test repeats it 50 times)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrcopt.humans.fitting import FitError
from hrcopt.humans.population import LognormalDuration, PopulationModel
from hrcopt.study import Study, StudySettings, StudyStore, load_puzzles
from hrcopt.study.fit import fit_study, legal_actions, turns_from_csv, turns_from_store
from hrcopt.study.simulate import simulate_study

ALPHA = np.array([4.8, 1.6, 1.6])
DURATIONS = {"g": LognormalDuration(math.log(7.0), 0.4), "w": LognormalDuration(math.log(5.0), 0.5),
             "b": LognormalDuration(math.log(9.0), 0.4)}
POPULATION = PopulationModel(("g", "w", "b"), ALPHA[None], DURATIONS)
QUICK = {"bootstrap": 0, "permutations": 20, "replications": 20}


def test_the_last_empty_slot_allows_no_error():
    puzzle = load_puzzles()["puzzle-2"]
    board = puzzle.empty_board()
    assert legal_actions(board) == ("g", "w", "b")
    cube = next(c for c in puzzle.cubes)
    board = board.place(cube.name, cube.slot)
    assert legal_actions(board) == ("g", "w")


def test_web_and_robot_loop_sessions_are_read_alike():
    from hrcopt.robot.loop import scripted_session

    store = StudyStore(":memory:")
    study = Study(store, load_puzzles(), clock=iter(np.arange(1000.0, 5000.0, 2.5)).__next__)
    web = study.create_participant(StudySettings(robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    study.start(web)
    for cube, slot in (("blue", "A"), ("orange", "A"), ("blue", "B")):  # Table 3's b, g, g
        study.play_turn(web, cube, slot)
    loop = study.create_participant(StudySettings(robot_delay_s=None), ["puzzle-2"])["sessions"][0]["id"]
    scripted_session(study, loop, ["w", "g"])
    data = turns_from_store(store)
    assert [(t.session, t.k, t.action, t.legal) for t in data.turns] == [
        (web, 1, "b", ("g", "w", "b")), (web, 2, "g", ("g", "w", "b")), (web, 3, "g", ("g", "w")),
        (loop, 1, "w", ("g", "w", "b")), (loop, 2, "g", ("g", "w"))]
    assert all(t.duration_s >= 0 and t.limit_s == 20.0 and not t.timed_out for t in data.turns)
    assert data.study["puzzles"] == [{"id": "puzzle-2", "kind": "study", "cubes": 2, "sessions": 2}]
    assert data.study["human_times"] == [20.0, 0.0, 20.0] and data.study["robot_times"] == [60.0, 20.0, 60.0]


def test_a_csv_of_turns_of_any_task(tmp_path):
    path = tmp_path / "turns.csv"
    rows = ["participant,session,k,action,legal,duration_s"]
    rng = np.random.default_rng(0)
    for p in range(6):
        for k in range(1, 13):
            a = ["pick", "idle", "drop"][int(rng.choice(3, p=[0.6, 0.3, 0.1]))]
            rows.append(f"P{p},S{p},{k},{a},pick|idle|drop,{rng.lognormal(1.5, 0.3):.3f}")
    rows.append("P0,S0,13,pick,pick|idle,2.0")
    path.write_text("\n".join(rows) + "\n")
    seen = list(dict.fromkeys(r.split(",")[3] for r in rows[1:]))
    assert turns_from_csv(path).actions == tuple(seen)  # default: the order of first appearance
    data = turns_from_csv(path, ("pick", "idle", "drop"))
    fit = fit_study(data, seed=2, **QUICK)
    assert fit.counts.sum() == 72 and fit.excluded_turns == 1
    assert set(fit.durations) == {"pick", "idle", "drop"}
    assert fit.model.actions == ("pick", "idle", "drop")
    assert fit.durations["pick"].mu_interval[0] < 1.5 < fit.durations["pick"].mu_interval[1]


@pytest.mark.parametrize("text, message", [
    ("person,action\nP1,g\n", "expected a column 'participant'"),
    ("participant,action\nP1,x\n", "not one of"),
    ("participant,action,duration_s\nP1,g,soon\n", ":2: column 'duration_s' must be a number"),
    ("participant,action,legal\nP1,b,g|w\n", "including the one played"),
    ("participant,action\n", "no rows"),
])
def test_bad_csv_files_name_the_line(tmp_path, text, message):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(FitError) as info:
        turns_from_csv(path, ("g", "w", "b") if "x" in text else None)
    assert message in str(info.value)


def _coverage(fit, truth) -> dict[str, list[bool]]:
    post = fit.posterior
    m = ALPHA / ALPHA.sum()
    iv = post.interval(post.mean_draws, fit.level)
    a_iv = post.interval(post.concentration_draws, fit.level)
    out = {"mean": list((iv[0] <= m) & (m <= iv[1])), "concentration": [bool(a_iv[0] <= ALPHA.sum() <= a_iv[1])],
           "participants": [], "durations": []}
    for i, person in enumerate(truth):
        assert fit.participant_ids[i] == person.id
        theta = np.array([person.probabilities[a] for a in "gwb"])
        out["participants"] += list((fit.participant_interval[0, i] <= theta) & (theta <= fit.participant_interval[1, i]))
    for a, d in fit.durations.items():
        true = DURATIONS[a]
        out["durations"] += [d.mu_interval[0] <= true.mu <= d.mu_interval[1], d.sigma_interval[0] <= true.sigma <= d.sigma_interval[1]]
    return out


def test_a_simulated_study_is_recovered():
    store = StudyStore(":memory:")
    truth = simulate_study(store, POPULATION, 20, seed=5)
    fit = fit_study(turns_from_store(store), seed=5, **QUICK)
    cover = _coverage(fit, truth)
    assert all(cover["mean"]) and all(cover["durations"])
    assert np.mean(cover["participants"]) >= 0.75
    assert fit.source["participants"] == 20 and fit.source["sessions"] == 100


@pytest.mark.slow
def test_credible_intervals_cover_the_truth_at_their_level_over_50_studies():
    totals: dict[str, list[bool]] = {"mean": [], "concentration": [], "participants": [], "durations": []}
    for rep in range(50):
        store = StudyStore(":memory:")
        truth = simulate_study(store, POPULATION, 20, seed=1000 + rep)
        fit = fit_study(turns_from_store(store), level=0.9, seed=rep, **QUICK)
        for k, v in _coverage(fit, truth).items():
            totals[k] += v
    rate = {k: float(np.mean(v)) for k, v in totals.items()}
    # 90 % intervals: 3000 participant probabilities, 150 population means, 300 duration parameters
    assert 0.86 <= rate["participants"] <= 0.94, rate
    assert 0.82 <= rate["mean"] <= 0.97, rate
    assert 0.84 <= rate["durations"] <= 0.96, rate
    assert rate["concentration"] >= 0.8, rate
