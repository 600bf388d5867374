"""The commands of the fitted human model end to end, in process: a simulated study, its fit, a
prediction, the fitted model in simulate, optimize, compare, serve and a scenario file, the
Bayes-adaptive robot; bad input is one line and exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrcopt.cli.main import run_app
from hrcopt.scenario import SCENARIO_DIR, load_scenario

POPULATION = """
[population]
actions = ["g", "w", "b"]
mean = { g = 0.6, w = 0.2, b = 0.2 }
concentration = 8

[durations]
g = { median_s = 7, sigma = 0.4 }
w = { median_s = 5, sigma = 0.5 }
b = { median_s = 9, sigma = 0.4 }
"""


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def fitted(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("fitted")
    (folder / "population.toml").write_text(POPULATION)
    assert run_app(["study", "simulate", "--population", str(folder / "population.toml"), "--participants", "12",
                    "--db", str(folder / "study.sqlite"), "--seed", "4", "--truth", str(folder / "truth.json")]) == 0
    assert run_app(["study", "fit", "--db", str(folder / "study.sqlite"), "--out", str(folder / "fit"), "--bootstrap", "20",
                    "--no-figures"]) == 0
    return folder


def test_simulate_then_fit_writes_the_model_and_the_report(fitted, capsys):
    truth = json.loads((fitted / "truth.json").read_text())
    assert len(truth["participants"]) == 12
    files = {p.name for p in (fitted / "fit").iterdir()}
    assert {"model.json", "fit.md", "population.csv", "participants.csv", "durations.csv", "learning.csv", "checks.csv"} <= files
    doc = json.loads((fitted / "fit" / "model.json").read_text())
    assert doc["format"] == "hrcopt-human-model" and len(doc["participants"]) == 12
    assert {p["id"] for p in doc["participants"]} == {p["id"] for p in truth["participants"]}
    code, out, err = run(capsys, "study", "fit", "--db", str(fitted / "study.sqlite"), "--out", str(fitted / "fit2"),
                         "--bootstrap", "0", "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert "alpha_draws" not in summary["population"] and summary["source"]["participants"] == 12
    assert (fitted / "fit2" / "probabilities.png").is_file() and (fitted / "fit2" / "checks.svg").is_file()


def test_predict_reads_the_model(fitted, capsys):
    code, out, err = run(capsys, "study", "predict", "--model", str(fitted / "fit" / "model.json"), "--draws", "20",
                         "--per-draw", "2", "--json", "--out", str(fitted / "predict"))
    assert code == 0, err
    doc = json.loads(out)
    assert {r["robot"] for r in doc["rows"]} == {"C1", "C2", "C3", "optimal"}
    assert {r["puzzle"] for r in doc["rows"]} <= {"puzzle-1", "puzzle-2", "puzzle-3", "puzzle-4", "puzzle-5"}
    assert (fitted / "predict" / "predict.md").is_file() and (fitted / "predict" / "predict.csv").is_file()


def test_the_other_commands_take_the_model(fitted, capsys):
    model = str(fitted / "fit" / "model.json")
    mean = json.loads((fitted / "fit" / "model.json").read_text())["population"]["mean"]
    code, out, err = run(capsys, "optimize", "--cubes", "3", "--ratio", "3", "--model", model, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["I1"] == pytest.approx(mean["g"]) and doc["I2"] == pytest.approx(mean["w"])
    code, out, err = run(capsys, "simulate", "--cubes", "3", "--ratio", "3", "--exact", "--model", model, "--json")
    assert code == 0, err
    rows = json.loads(out)["rows"]
    assert len(rows) == 1 and rows[0]["I1"] == pytest.approx(mean["g"])
    code, out, err = run(capsys, "compare", "--out", str(fitted / "cmp"), "--cubes", "2", "--ratios", "5", "--pass-times", "0",
                         "--games", "20", "--planner", "optimal", "--no-figures", "--model", model, "--json")
    assert code == 0, err
    for args, message in ((["optimize", "--cubes", "3", "--ratio", "3", "--model", model, "--i1", "0.5"], "not both"),
                          (["optimize", "--cubes", "3", "--ratio", "3"], "--model FILE"),
                          (["simulate", "--model", str(fitted / "none.json")], "no such human-model file"),
                          (["compare", "--model", model, "--prior", "1,1,1"], "not both"),
                          (["study", "fit", "--out", str(fitted / "x")], "--db FILE"),
                          (["study", "predict", "--model", model, "--metrics", "C7"], "unknown robot 'C7'"),
                          (["study", "simulate", "--population", model, "--participants", "0", "--db", str(fitted / "s2.sqlite")],
                           "participants")):
        code, out, err = run(capsys, *args)
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, (args, err)


def test_serve_takes_the_model_for_c3(fitted):
    from fastapi.testclient import TestClient

    from hrcopt.humans.population import load_human_model
    from hrcopt.service import create_app
    from hrcopt.study import StudyStore

    model = load_human_model(fitted / "fit" / "model.json")
    human = model.behaviour()
    request = {"metrics": "C3", "given": {"human": "g"}}
    app = create_app(fitted / "served.sqlite", "t" * 20, human_model=model)
    with TestClient(app) as client:
        answer = client.post("/v1/decide", json=request)
        assert answer.status_code == 200, answer.text
        given = client.post("/v1/decide", json={**request, "humans": {"human": model.probabilities}}).json()
        assert answer.json()["quantities"] == given["quantities"] and answer.json()["quantities"]
        p = client.post("/v1/admin/participants", json={"case": "C3", "puzzles": ["puzzle-2"]},
                        headers={"Authorization": "Bearer " + "t" * 20})
        assert p.status_code == 201, p.text
    session = StudyStore(fitted / "served.sqlite", read_only=True).sessions()[0]
    assert session["i1"] == pytest.approx(human.probabilities["g"]) and session["i2"] == pytest.approx(human.probabilities["w"])
    plain = create_app(fitted / "plain.sqlite", "t" * 20)
    with TestClient(plain) as client:
        assert client.post("/v1/decide", json=request).status_code == 422


def test_a_scenario_file_names_the_model(fitted, capsys):
    over = f'extends = "{SCENARIO_DIR / "assembly_c3.toml"}"\n\n[behaviour]\nhuman = '  # the shipped C3, its human fitted
    scenario = fitted / "c3_fitted.toml"
    scenario.write_text(over + '"fit/model.json"\n')
    loaded = load_scenario(scenario)
    mean = json.loads((fitted / "fit" / "model.json").read_text())["population"]["mean"]
    assert loaded.behaviour["human"] == pytest.approx(mean)
    code, out, err = run(capsys, "run", str(scenario))
    assert code == 0, err
    scenario.write_text(over + '"missing.json"\n')
    code, out, err = run(capsys, "run", str(scenario))
    assert code == 2 and "behaviour.human" in err and "missing.json" in err


def test_the_bayes_command(capsys, tmp_path):
    code, out, err = run(capsys, "bayes", "--prior", "2,1,1", "--cubes", "2", "--ratios", "5", "--horizon", "10", "--humans", "6",
                         "--json", "--out", str(tmp_path / "b"))
    assert code == 0, err
    rows = json.loads(out)["rows"]
    by = {r["robot"]: r for r in rows}
    assert by["bayes-adaptive"]["population_value"] <= by["posterior-mean"]["population_value"] + 1e-9
    for name in ("bayes-adaptive", "posterior-mean"):
        assert by[name]["population_low"] <= by[name]["population_value"] <= by[name]["population_high"]
    assert (tmp_path / "b" / "bayes.csv").is_file()
    code, out, err = run(capsys, "bayes", "--grid", "--cubes", "2", "--ratios", "5", "--horizon", "6", "--json")
    assert code == 0, err
    grid = json.loads(out)["rows"]
    assert len(grid) == 65 and all(r["gain_s"] >= -1e-9 for r in grid)
    code, out, err = run(capsys, "bayes", "--grid", "--prior", "1,1,1")
    assert code == 2 and "one of" in err
    code, out, err = run(capsys, "bayes", "--grid", "--cubes", "2", "--horizon", "6", "--workers", "2", "--cluster", "tcp://127.0.0.1:9")
    assert code == 2 and "not both" in err


@pytest.mark.slow
def test_no_gain_is_claimed_where_the_brackets_overlap(capsys):
    """Dirichlet(2, 10, 1), two cubes at 1:3, H = 8: on the truncated model the robot gained
    1.76 s, but its true value was 101.69 s against the posterior-mean robot's 90.26 s. Now its
    value lies in its own bracket and, the brackets overlapping, no gain is claimed (on the paper's
    model, where the human may err on the last slot)."""
    code, out, err = run(capsys, "bayes", "--prior", "2,10,1", "--cubes", "2", "--ratios", "3", "--horizon", "8", "--humans", "20",
                         "--last-slot-errors")
    assert code == 0, err
    assert "warning: no gain established" in err and "gain of the Bayes-adaptive robot" not in err
    rows = {line.split()[0]: line for line in out.splitlines() if line.strip().startswith(("bayes-adaptive", "posterior-mean"))}
    for name, line in rows.items():
        value, low, high = (float(x) for x in line.replace("[", " ").replace("]", " ").replace(",", " ").split()[-3:])
        assert low <= value <= high, name


def test_study_simulate_plays_a_protocol_file_and_says_a_bad_one_before_opening_the_study(fitted, capsys, tmp_path):
    protocol = tmp_path / "protocol.toml"
    protocol.write_text('[protocol]\ntraining = []\npuzzles = ["puzzle-2"]\ndrawn = 1\nconditions = ["C1", "C2"]\n')
    population = str(fitted / "population.toml")
    code, out, err = run(capsys, "study", "simulate", "--population", population, "--participants", "2", "--db",
                         str(tmp_path / "s.sqlite"), "--protocol", str(protocol))
    assert code == 0 and "2 simulated participants (4 sessions)" in out, err
    from hrcopt.study import StudyStore

    assert [s["case_name"] for s in StudyStore(tmp_path / "s.sqlite").sessions()] == ["C1", "C2", "C2", "C1"]
    protocol.write_text('[protocol]\ntraining = []\npuzzles = ["puzzle-2"]\ndrawn = 1\nconditions = ["C7"]\n')
    code, out, err = run(capsys, "study", "simulate", "--population", population, "--participants", "2", "--db",
                         str(tmp_path / "bad.sqlite"), "--protocol", str(protocol))
    assert code == 2 and "unknown metric set 'C7'" in err and not (tmp_path / "bad.sqlite").exists()
