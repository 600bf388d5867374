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
from hrcopt.study.fit import fit_stages, fit_study, legal_actions, turns_from_csv, turns_from_store
from hrcopt.study.simulate import simulate_study

from .helpers import pick_idle_drop_csv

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
    pick_idle_drop_csv(path, 6)
    with path.open("a") as f:
        f.write("P0,S0,13,pick,pick|idle,2.0\n")
    with pytest.raises(FitError, match=":2: action 'idle' is not one of the task's actions g, w, b"):
        turns_from_csv(path)  # the action set is the task's, not the file's
    data = turns_from_csv(path, ("pick", "idle", "drop"))
    stages: list[str] = []
    fit = fit_study(data, seed=2, **QUICK, advance=stages.append)
    assert stages == list(fit_stages(data.actions)) == ["population", "duration of pick", "duration of idle",
                                                        "duration of drop", "learning", "checks"]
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


def _puzzle_csv(tmp_path, rows: list[str], header: str = "participant,session,k,action,legal,duration_s,timed_out,limit_s"):
    """A CSV of puzzle turns: three participants of 12 ordinary turns each, then ``rows``."""
    rng = np.random.default_rng(4)
    lines = [header]
    columns = header.split(",")
    for p in range(3):
        for k in range(1, 13):
            a = "gwb"[int(rng.choice(3, p=[0.6, 0.25, 0.15]))]
            cells = {"participant": f"P{p}", "session": f"S{p}", "k": str(k), "action": a, "legal": "g|w|b",
                     "duration_s": f"{rng.lognormal(math.log(7.0), 0.4):.3f}", "timed_out": "0", "limit_s": "20", "grace_s": "2"}
            lines.append(",".join(cells[c] for c in columns))
    path = tmp_path / "turns.csv"
    path.write_text("\n".join([lines[0], *rows, *lines[1:]]) + "\n")
    return path


def test_a_typo_is_refused_not_made_an_action(tmp_path):
    """A typo in the first row made a new action set (g, w, b and the typo, in order of first
    appearance): now the task's actions are the only ones, and the message lists them in order."""
    path = _puzzle_csv(tmp_path, ["P0,S0,99,B,g|w|b,3.0,0,20"])
    with pytest.raises(FitError, match=r":2: action 'B' is not one of the task's actions g, w, b$"):
        turns_from_csv(path)


def test_a_turn_recorded_twice_is_refused(tmp_path):
    """Duplicated rows were counted twice (the concentration fell from 15.87 to 8.71)."""
    path = _puzzle_csv(tmp_path, ["P0,S0,1,g,g|w|b,3.0,0,20"])
    with pytest.raises(FitError, match="turn 1 of session 'S0' is recorded twice"):
        turns_from_csv(path)


def test_a_duration_over_the_limit_is_a_timeout_or_censored_when_the_file_says_so(tmp_path):
    """A 21 s move under a 20 s limit was an exact observation at the limit inside a truncated
    likelihood; now it is refused, or, given the grace within which it counts, censored."""
    with pytest.raises(FitError, match=r":2: duration_s 21 s is above limit_s 20 s \(\+ 0 s grace\) and the turn did not"):
        turns_from_csv(_puzzle_csv(tmp_path, ["P0,S0,99,g,g|w|b,21.0,0,20"]))
    path = _puzzle_csv(tmp_path, ["P0,S0,99,g,g|w|b,21.0,0,20,2"],
                       "participant,session,k,action,legal,duration_s,timed_out,limit_s,grace_s")
    fit = fit_study(turns_from_csv(path), seed=1, **QUICK)
    assert fit.durations["g"].censored == 1 and fit.durations["g"].truncated


def test_durations_in_milliseconds_are_refused_with_the_reason(tmp_path):
    path = _puzzle_csv(tmp_path, [])
    text = path.read_text().splitlines()
    rows = [r.split(",") for r in text[1:]]
    path.write_text("\n".join([text[0], *(",".join([*r[:5], f"{1000 * float(r[5]):.0f}", *r[6:]]) for r in rows)]) + "\n")
    with pytest.raises(FitError, match=r"36 of 36 durations are above their turn limit .* are these milliseconds\?"):
        turns_from_csv(path)


def test_a_timeout_is_a_pass(tmp_path):
    """timed_out=1 on a g row was counted as a g."""
    with pytest.raises(FitError, match=r":2: a timeout \(timed_out=1\) is a turn left to the clock, recorded as the pass 'w'; "
                                       "this one is 'g'"):
        turns_from_csv(_puzzle_csv(tmp_path, ["P0,S0,99,g,g|w|b,22.0,1,20"]))
    data = turns_from_csv(_puzzle_csv(tmp_path, ["P0,S0,99,w,g|w|b,22.0,1,20"]))
    assert sum(t.timed_out for t in data.turns) == 1


def test_what_the_data_cannot_say_is_a_warning(tmp_path):
    """A CSV without a 'legal' column (its last-slot turns counted silently), one participant,
    and a learning test against the puzzle order when every session is the first puzzle (it
    printed p = 1.000): each a warning in the fit and in model.json."""
    path = _puzzle_csv(tmp_path, [], "participant,session,k,action,duration_s")
    one = tmp_path / "one.csv"
    one.write_text("\n".join(line for line in path.read_text().splitlines() if not line.startswith(("P1", "P2"))) + "\n")
    fit = fit_study(turns_from_csv(one), seed=1, **QUICK)
    puzzle = next(t for t in fit.learning if t.against == "puzzle")
    assert puzzle.p_value is None and puzzle.verdict == "not testable (the puzzle does not vary within any participant)"
    assert fit.document()["learning"][1]["p_value"] is None
    warnings = fit.document()["warnings"]
    assert warnings == list(fit.warnings) and len(warnings) == 3
    assert "has no column 'legal'" in warnings[0] and warnings[1].startswith("one participant (P0)")
    assert warnings[2] == "learning: P(g) against the puzzle: not testable (the puzzle does not vary within any participant)"
    assert fit_study(turns_from_csv(_puzzle_csv(tmp_path, [])), seed=1, **QUICK).warnings == (
        "learning: P(g) against the puzzle: not testable (the puzzle does not vary within any participant)",)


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
