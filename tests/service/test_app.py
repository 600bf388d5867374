"""The study service's API in-process: the robot's decision, the participant and experimenter
endpoints, bad input to every endpoint (a 4xx with a clear message, nothing changed), blinding,
a locked, read-only or damaged database, the turn's deadline, retries, strict validation, the
OpenAPI description and the security headers."""

from __future__ import annotations

import json
import math
import re
import warnings
from pathlib import Path

import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hrcopt.core import write_state
from hrcopt.scenario import load_scenario
from hrcopt.service import create_app
from hrcopt.tasks.assembly import Durations, robot

from tests.service.conftest import ADMIN, TOKEN


@pytest.fixture
def app(tmp_path):
    return create_app(tmp_path / "study.sqlite", TOKEN, robot_delay_s=0.0)


@pytest.fixture
def client(app):
    return TestClient(app)


def participant(client, **body):
    r = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-2"], **body}, headers=ADMIN)
    assert r.status_code == 201, r.text
    doc = r.json()
    return doc, {"X-Participant-Key": doc["access_key"]}, doc["sessions"][0]["id"]


def snapshot(app):
    store = app.state.store
    return {t: store.table(t) for t in ("participants", "sessions", "turns")}


STUDY = {"human_times": [20, 0, 20], "robot_times": [60, 20, 60]}


@pytest.mark.parametrize("case", ["C1", "C2"])
@pytest.mark.parametrize("human", ["g", "w", "b"])
def test_decide_returns_the_assembly_robots_action_and_utilities(client, case, human):
    r = client.post("/v1/decide", json={"metrics": case, "given": {"human": human}, "parameters": STUDY})
    assert r.status_code == 200
    d = robot(case, Durations((20, 0, 20), (60, 20, 60))).decide(human)
    doc = r.json()
    assert (doc["task"], doc["metrics"], doc["agent"], doc["action"]) == ("assembly", case, "robot", d.robot_action)
    assert doc["utilities"] == pytest.approx(d.utilities) and doc["quantities"] == {}
    assert doc["action"] in doc["alternatives"]


def test_decide_c3_with_the_human_model_gives_t_c1_and_t_c2(client):
    # with a robot wait of 0 s, a reliable human makes C2 faster (Eq. 15): the robot yields
    r = client.post("/v1/decide", json={"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 0.9, "w": 0.05, "b": 0.05}},
                                        "parameters": {"robot_times": [60, 0, 60]}})
    doc = r.json()
    assert r.status_code == 200 and doc["quantities"]["t_C2"] < doc["quantities"]["t_C1"] and doc["action"] == "w"
    r = client.post("/v1/decide", json={"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 0.2, "w": 0.1, "b": 0.7}},
                                        "parameters": {"robot_times": [60, 0, 60]}})
    assert r.json()["action"] == "g"  # an error-prone human: C1's reactions


def test_decide_serves_any_registered_task(client):
    """Two humans and a robot (the team variant): the robot decides after both humans (Eq. 13)."""
    r = client.post("/v1/decide", json={"task": "assembly-team", "parameters": {"correction": "deferred"}, "metrics": "C2",
                                        "given": {"human1": "g", "human2": "b"}})
    assert r.status_code == 200, r.text
    assert (r.json()["agent"], r.json()["action"]) == ("robot", "w")
    bad = client.post("/v1/decide", json={"task": "puzle", "metrics": "C2", "given": {"human": "g"}})
    assert bad.status_code == 422 and "unknown task 'puzle'" in bad.json()["detail"]
    state = client.post("/v1/decide", json={"metrics": "C1", "given": {"human": "g"}, "state": {"placed": 2, "wrong": False}})
    assert state.status_code == 200 and state.json()["action"] == "g"
    last = client.post("/v1/decide", json={"metrics": "C1", "given": {"human": "g"}, "state": {"placed": 3, "wrong": False}})
    assert last.status_code == 422 and "no agent acts" in last.json()["detail"]  # the human's g completed the puzzle


HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


@pytest.fixture
def handover(tmp_path):
    """The service of a server started with the shipped handover example (hrcopt serve --scenario)."""
    return TestClient(create_app(tmp_path / "study.sqlite", TOKEN, robot_delay_s=0.0, scenarios=[HANDOVER]))


def test_decide_in_every_reachable_state_of_a_scenario_task_is_the_tabulated_policy(handover):
    """Every state of the handover an iteration starts from (tabulate's), every action of the
    worker, every metric set of the file: /v1/decide answers the cobot's action of the robot's
    policy over the task's table, or, when the worker's action completes the task (the last part
    fastened), that no agent acts."""
    scenario = load_scenario(HANDOVER)
    table = scenario.task.table
    worker = scenario.agents[0]
    assert table.n_states == 6
    for metrics in scenario.metric_sets:
        policy = scenario.policy(metrics)
        decided = 0
        for i, start in enumerate(table.states):
            state = write_state(scenario.task, start)
            for action in worker.action_names:
                body = {"task": "handover", "metrics": metrics, "given": {"worker": action}, "state": state}
                r = handover.post("/v1/decide", json=body)
                node = next((int(n) for n in table.decisions if table.node_state[n] == i and table.turns[n].given == body["given"]), None)
                if node is None:
                    assert start.apply(0, action).complete
                    assert r.status_code == 422 and "no agent acts" in r.json()["detail"], (metrics, state, action)
                    continue
                assert r.status_code == 200, r.text
                doc = r.json()
                legal = table.legal[node]
                assert (doc["agent"], doc["action"]) == ("cobot", legal[policy[node]]), (metrics, state, action)
                assert doc["action"] in doc["alternatives"] and set(doc["alternatives"]) <= set(legal)
                assert doc["utilities"][doc["action"]] == max(doc["utilities"][a] for a in legal)
                decided += 1
        assert decided == len(table.decisions) == 15


def test_decide_in_a_state_of_the_registered_gutter_task(client):
    """The gutter task of Sec. 3 (both agents act at once) by its own d_{M,S}: the robot's
    angle, by dominance, of the values value iteration learned (Eq. 8), at the ball's position
    and velocity the state gives; the human's move is not seen, so none is given."""
    from hrcopt.tasks.gutter import GutterTask
    from hrcopt.tasks.gutter.learning import trained_policy
    from hrcopt.tasks.gutter.rules import TIME_ONLY

    policy = trained_policy(GutterTask(), TIME_ONLY)
    for x, v in [(-0.4, 0.0), (0.3, 0.2)]:
        state = {"ball_position": x, "ball_velocity": v, "tremor": 0.5}
        r = client.post("/v1/decide", json={"task": "gutter", "metrics": "time", "given": {}, "state": state})
        assert r.status_code == 200, r.text
        doc = r.json()
        assert (doc["agent"], doc["action"]) == ("robot", policy.decide_action(x, v))
        assert list(doc["utilities"].values()) == pytest.approx(policy.action_values(x, v))
    seen = client.post("/v1/decide", json={"task": "gutter", "metrics": "time", "given": {"human": "+12deg"},
                                           "state": {"ball_position": -0.4}})
    assert seen.status_code == 422 and "no agent sees the others' actions" in seen.json()["detail"]
    bad = client.post("/v1/decide", json={"task": "gutter", "metrics": "time", "given": {}, "state": {"ball_position": 2}})
    assert bad.status_code == 422 and "ball_position" in bad.json()["detail"]


@pytest.mark.parametrize("state, message", [
    ({"done": 4}, "done must be an integer in 0..3, got 4"),
    ({"done": "2"}, 'done must be an integer in 0..3, got "2"'),
    ({"done": 1, "tool": True}, 'unknown key "tool" in a state of task \'handover\'; expected done, tool_ready, misaligned'),
    ({"misaligned": 1}, "misaligned must be true or false, got 1"),
    ({"done": 1, "misaligned": True}, 'state {"done": 1, "tool_ready": false, "misaligned": true} of task \'handover\' is not '
                                      "reached by legal play"),
    ({"done": 3}, "the task is complete: no iteration is played from this state"),
])
def test_decide_refuses_a_state_that_is_not_one_of_the_scenario_tasks(handover, state, message):
    r = handover.post("/v1/decide", json={"task": "handover", "metrics": "fast", "given": {"worker": "wait"}, "state": state})
    assert r.status_code == 422 and message in r.json()["detail"]


def test_decide_names_a_task_that_reads_no_state(client):
    from hrcopt.tasks import TASKS, register_task

    register_task("no-codec", lambda: type("NoCodec", (), {"name": "no-codec"})())
    try:
        r = client.post("/v1/decide", json={"task": "no-codec", "metrics": "C2", "given": {}, "state": {"step": 1}})
    finally:
        TASKS.unregister("no-codec")
    assert r.status_code == 422 and "task 'no-codec' does not read states from JSON" in r.json()["detail"]


def test_the_openapi_description_documents_decide(client):
    spec = client.get("/openapi.json").json()
    assert "/v1/decide" in spec["paths"]
    assert "DecideIn" in spec["components"]["schemas"] and "DecideOut" in spec["components"]["schemas"]
    decide_in = spec["components"]["schemas"]["DecideIn"]
    state = decide_in["properties"]["state"]
    assert "units done" in state["description"] and "placed" in state["description"]
    states = [e["state"] for e in decide_in["examples"] if "state" in e]
    assert {"placed": 2, "wrong": False} in states and {"done": 0, "tool_ready": True, "misaligned": False} in states
    # no page that would make the browser fetch JavaScript from a CDN
    assert client.get("/docs").status_code == 404 and client.get("/redoc").status_code == 404


def test_every_example_of_the_openapi_description_is_answered(handover):
    """The examples of DecideIn (the puzzle, its state, the handover line's state, the gutter's)
    are requests the service answers, the robot's action one of its legal ones."""
    examples = handover.get("/openapi.json").json()["components"]["schemas"]["DecideIn"]["examples"]
    assert {e.get("task", "assembly") for e in examples} == {"assembly", "handover", "gutter"}
    for example in examples:
        r = handover.post("/v1/decide", json=example)
        assert r.status_code == 200, (example, r.text)
        assert r.json()["action"] in r.json()["alternatives"]


STUDY_DOC = Path(__file__).resolve().parents[2] / "docs" / "study.md"


def test_the_answers_docs_study_shows_are_the_services(handover):
    """Each ``curl ... -d '<body>'`` of docs/study.md followed by its answer in full (``# {...}``
    without an elision) is answered so by the service started with the handover example."""
    shown = re.findall(r"curl -s http://127\.0\.0\.1:8000/v1/decide [^\n]*\\\n\s+-d '([^']*)'\n# (\{[^\n]*\})\n",
                       STUDY_DOC.read_text())
    full = [(json.loads(body), json.loads(answer)) for body, answer in shown if "..." not in answer]
    assert sum(b.get("task") == "handover" and "state" in b for b, _ in full) == 2
    for body, answer in full:
        assert handover.post("/v1/decide", json=body).json() == answer, body


@pytest.mark.parametrize("body, status, message", [
    ({"metrics": "C9", "given": {"human": "g"}}, 422, "unknown metric set 'C9'"),
    ({"metrics": "C2", "given": {"human": "x"}}, 422, "cannot play 'x' now; legal actions: g, w, b"),
    ({"metrics": "C2"}, 422, "given: Field required"),
    ({"metrics": "C3", "given": {"human": "g"}}, 422, "reads t_C1, t_C2 (Eq. 15)"),
    ({"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 1.5, "w": 0, "b": 0}}}, 422, "P(g) must be in [0, 1], got 1.5"),
    ({"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 0.7, "w": 0.6, "b": 0}}}, 422, "probabilities must sum to 1"),
    ({"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 0.7, "w": 0.3, "x": 0}}}, 422, "gives a probability to 'x'"),
    ({"metrics": "C2", "given": {"human": "g"}, "parameters": {"human_times": [20, 0, -1]}}, 422, "must be"),
    ({"metrics": "C2", "given": {"human": "g"}, "parameters": {"robot_times": [0, 0, 60]}}, 422, "robot time of 'g' must be > 0"),
    ({"metrics": "C2", "given": {"human": "g"}, "parameters": {"colour": "red"}}, 422, "task 'assembly' has no parameter 'colour'"),
    ({"metrics": "C2", "given": {"robot": "g"}}, 422, "'robot' is not one of them"),
    ({"metrics": "C2", "given": {"human": "g"}, "state": {"placed": 9}}, 422, "placed must be an integer in 0..4, got 9"),
    ({"metrics": "C2", "given": {"human": "g"}, "extra": 1}, 422, "extra: Extra inputs are not permitted"),
    ([1, 2], 422, "invalid request"),
])
def test_decide_refuses_bad_input_with_a_clear_message(client, body, status, message):
    r = client.post("/v1/decide", json=body)
    assert r.status_code == status
    assert message in r.json()["detail"]


def test_malformed_json_and_a_1_mb_body_are_refused_and_the_server_keeps_serving(client, app):
    before = snapshot(app)
    r = client.post("/v1/decide", content=b'{"metrics": "C2", "given": ', headers={"Content-Type": "application/json"})
    assert r.status_code == 400 and r.json()["detail"].startswith("malformed JSON body")
    big = json.dumps({"metrics": "C2", "given": {"human": "g"}, "pad": "x" * (1 << 20)}).encode()
    for path in ("/v1/decide", "/v1/admin/participants"):
        r = client.post(path, content=big, headers={"Content-Type": "application/json", **ADMIN})
        assert r.status_code == 413 and "too large" in r.json()["detail"]

    def chunks():  # no Content-Length: the limit still applies while reading
        for _ in range(32):
            yield b"x" * 65536

    r = client.post("/v1/decide", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert snapshot(app) == before
    assert client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "b"}}).json()["action"] == "c"


def test_experimenter_endpoints_need_the_token(client):
    for method, path in [("GET", "/v1/admin/participants"), ("GET", "/v1/admin/sessions"), ("POST", "/v1/admin/participants"),
                         ("GET", "/v1/admin/export/turns.csv"), ("GET", "/v1/admin/report"), ("GET", "/v1/admin/puzzles")]:
        for headers in ({}, {"Authorization": "Bearer wrong"}):
            r = client.request(method, path, json={}, headers=headers)
            assert r.status_code == 401, (path, headers)
            assert "experimenter token" in r.json()["detail"]


def test_a_whole_session_over_the_api(client):
    doc, key, sid = participant(client)
    assert client.get("/v1/me", headers=key).json()["current_session"] == sid
    state = client.post(f"/v1/sessions/{sid}/start", headers=key).json()
    assert state["status"] == "active" and "slot" not in state["puzzle"]["cubes"][0]  # the solution stays hidden
    answers = []
    for k, (cube, slot) in enumerate([("blue", "A"), ("orange", "A"), ("blue", "B")], start=1):
        r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot}, headers=key)
        assert r.status_code == 200, r.text
        answers.append(r.json()["turn"]["robot_says"])
    assert answers == ["Take the blue cube off slot A.", "I pass my turn.", None]
    assert r.json()["state"]["status"] == "finished" and r.json()["state"]["task_time_s"] == 140.0
    rep = client.get("/v1/admin/report", headers=ADMIN).json()
    assert [(s["measured_total_s"], s["deduced_total_s"]) for s in rep["sessions"]] == [(140.0, 160.0)]
    csv = client.get("/v1/admin/export/turns.csv", headers=ADMIN)
    assert csv.status_code == 200 and len(csv.text.strip().splitlines()) == 4
    assert client.get("/v1/admin/export/turns.parquet", headers=ADMIN).content[:4] == b"PAR1"
    assert client.get("/v1/admin/export/secrets.csv", headers=ADMIN).status_code == 404


def test_the_paper_protocol_and_the_case_are_assigned_by_the_experimenter(client):
    r = client.post("/v1/admin/participants", json={"case": "C3", "i1": 0.6, "i2": 0.2, "seed": 3}, headers=ADMIN)
    doc = r.json()
    assert r.status_code == 201 and doc["id"].startswith("P-")
    assert [s["kind"] for s in doc["sessions"]] == ["training", "training", "study", "study", "study"]
    assert {s["case"] for s in doc["sessions"]} == {"C3"} and doc["sessions"][0]["i1"] == 0.6
    listed = client.get("/v1/admin/sessions", headers=ADMIN).json()
    assert len(listed) == 5


@pytest.mark.parametrize("body, message", [
    ({"case": "C7"}, "unknown metric set 'C7'"),
    ({"case": "C3"}, "reads t_C1, t_C2 (Eq. 15)"),
    ({"case": "C3", "i1": 0.5, "i2": 0.7}, "I1 + I2 must be <= 1"),
    ({"case": "C3", "i1": 0.5}, "needs both I1 and I2"),
    ({"puzzles": ["puzzle-9"]}, "unknown puzzle 'puzzle-9'"),
    ({"puzzles": []}, "at least one puzzle"),
    ({"turn_limit_s": -3}, "turn_limit_s must be in"),
    ({"turn_limit_s": "20"}, "turn_limit_s: Input should be a valid number (got '20')"),
    ({"case": "C3", "i1": True, "i2": 0.2}, "i1: Input should be a valid number (got True)"),
    ({"case": "C3", "i1": "0.6", "i2": 0.2}, "i1: Input should be a valid number (got '0.6')"),
    ({"puzzles": ["puzzle-2"] * 5000}, "puzzles: List should have at most 20 items"),
    ({"puzzles": ["x" * 65]}, "puzzles.0: String should have at most 64 characters"),
    ({"human_times": [20, 0]}, "human_times: List should have at least 3 items"),
    ({"human_times": [20, 0, 20, 4]}, "human_times: List should have at most 3 items"),
    ({"seed": -1}, "seed: Input should be greater than or equal to 0"),
    ({"seed": 1.5}, "seed: Input should be a valid integer"),
    ({"robot_delay_s": 1e9}, "robot_delay_s must be in"),
    ({"name": "Alice"}, "name: Extra inputs are not permitted"),
])
def test_creating_a_participant_refuses_bad_input_and_changes_nothing(client, app, body, message):
    before = snapshot(app)
    r = client.post("/v1/admin/participants", json=body, headers=ADMIN)
    assert r.status_code == 422 and message in r.json()["detail"]
    assert snapshot(app) == before


def test_bad_turns_get_4xx_and_change_nothing(client, app):
    _, key, sid = participant(client)
    _, other_key, other_sid = participant(client)
    r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "blue", "slot": "A"}, headers=key)
    assert r.status_code == 409 and "has not started" in r.json()["detail"]
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    before = snapshot(app)
    bad = [
        ({"turn": 1, "cube": "red", "slot": "A"}, key, sid, 422, "unknown cube 'red'"),
        ({"turn": 1, "cube": "blue", "slot": "Q"}, key, sid, 422, "unknown slot 'Q'"),
        ({"turn": 1, "cube": "blue"}, key, sid, 422, "needs a cube and a slot"),
        ({"turn": 1, "pass": True, "cube": "blue", "slot": "A"}, key, sid, 422, "names no cube"),
        ({"turn": 5, "pass": True}, key, sid, 409, "turn 5 does not follow"),
        ({"pass": True}, key, sid, 422, "turn: Field required"),
        ({"turn": 1, "pass": "maybe"}, key, sid, 422, "pass: Input should be a valid boolean"),
        ({"turn": 1, "pass": True, "client_duration_s": -4}, key, sid, 422, "client_duration_s: Input should be greater than or equal to 0"),
        ({"turn": 1, "pass": True}, other_key, sid, 404, "no session"),     # another participant's session id
        ({"turn": 1, "pass": True}, {}, sid, 404, "no session"),            # no key
        ({"turn": 1, "pass": True}, key, "S-DOESNOTEXIST", 404, "no session"),
        ({"turn": 1, "pass": True}, key, "../../etc", 404, "Not Found"),
    ]
    for body, headers, session, status, message in bad:
        r = client.post(f"/v1/sessions/{session}/turns", json=body, headers=headers)
        assert r.status_code == status, (body, r.text)
        assert message in r.json()["detail"], (body, r.text)
    r = client.post(f"/v1/sessions/{sid}/turns", content=b"{not json", headers={**key, "Content-Type": "application/json"})
    assert r.status_code == 400 and "malformed JSON" in r.json()["detail"]
    assert client.get(f"/v1/sessions/{sid}", headers=other_key).status_code == 404
    assert client.post(f"/v1/sessions/{sid}/start", headers=other_key).status_code == 404
    assert client.get("/v1/me", headers={"X-Participant-Key": "nope"}).status_code == 404
    assert snapshot(app) == before
    # a finished session refuses more turns
    for k, (cube, slot) in enumerate([("orange", "A"), ("blue", "B")], start=1):
        assert client.post(f"/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot}, headers=key).status_code == 200
    done = snapshot(app)
    r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 3, "pass": True}, headers=key)
    assert r.status_code == 409 and "is finished" in r.json()["detail"]
    assert client.post(f"/v1/sessions/{sid}/start", headers=key).status_code == 409
    assert snapshot(app) == done
    assert client.get("/healthz").json() == {"ok": True, "database": {"writable": True, "reason": None, "journal_mode": "wal"}}


def test_pages_are_served(client):
    assert "participant.js" in client.get("/").text
    assert "experimenter.js" in client.get("/experimenter").text
    assert client.get("/static/participant.js").status_code == 200


def test_repeated_decisions_are_served_from_the_cache_with_the_same_answer(client, app):
    body = {"metrics": "C2", "given": {"human": "w"}, "parameters": {"robot_times": [60, 20, 60]}}
    first = client.post("/v1/decide", json=body)
    second = client.post("/v1/decide", json=body)
    assert first.status_code == second.status_code == 200
    assert first.content == second.content and first.headers["content-type"] == second.headers["content-type"]
    assert second.json()["action"] == "g"
    for _ in range(2):  # an error is never cached: it is checked again and explained each time
        r = client.post("/v1/decide", json={"metrics": "C3", "given": {"human": "w"}})
        assert r.status_code == 422 and "reads t_C1, t_C2 (Eq. 15)" in r.json()["detail"]



def test_a_new_body_with_inputs_decided_before_gets_the_same_answer_and_errors_are_still_explained(client):
    """Another spacing and key order of the same inputs: validated in full, then answered from
    the decision table, byte for byte as the first time; 1, 1.0 and true are not confused."""
    body = {"metrics": "C2", "given": {"human": "b"}, "parameters": {"cubes": 3, "robot_times": [60, 20, 60]}}
    first = client.post("/v1/decide", json=body)
    again = client.post("/v1/decide", content=json.dumps(dict(reversed(list(body.items()))), indent=2),
                        headers={"Content-Type": "application/json"})
    assert first.status_code == again.status_code == 200 and first.content == again.content
    assert first.json()["action"] == "c" and again.headers["content-length"] == str(len(first.content))
    for cubes in (True, 3.0):
        r = client.post("/v1/decide", json={**body, "parameters": {"cubes": cubes, "robot_times": [60, 20, 60]}})
        assert r.status_code == 422 and f"cubes must be an integer >= 1, got {cubes}" in r.json()["detail"], r.text
    padded = client.post("/v1/decide", content=json.dumps({**body, "extra": 1}) + " " * 50, headers={"Content-Type": "application/json"})
    assert padded.status_code == 422 and "extra: Extra inputs are not permitted" in padded.json()["detail"]


# -- blinding ---------------------------------------------------------------------------------------
def keys_and_values(doc, keys=None, values=None):
    keys = set() if keys is None else keys
    values = [] if values is None else values
    if isinstance(doc, dict):
        for k, v in doc.items():
            keys.add(k)
            keys_and_values(v, keys, values)
    elif isinstance(doc, list):
        for v in doc:
            keys_and_values(v, keys, values)
    else:
        values.append(doc)
    return keys, values


@pytest.mark.parametrize("case, model", [("C2", {}), ("C3", {"i1": 0.6, "i2": 0.2})])
def test_participants_never_see_the_condition_nor_the_utilities(client, case, model):
    doc, key, sid = participant(client, case=case, **model)
    seen = [client.get("/v1/me", headers=key), client.post(f"/v1/sessions/{sid}/start", headers=key),
            client.get(f"/v1/sessions/{sid}", headers=key)]
    for k, (cube, slot) in enumerate([("blue", "A"), ("orange", "A"), ("blue", "B")], start=1):
        seen.append(client.post(f"/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot}, headers=key))
        if seen[-1].json()["state"]["status"] == "finished":
            break
    seen.append(client.get(f"/v1/sessions/{sid}", headers=key))
    for r in seen:
        assert r.status_code == 200, r.text
        keys, values = keys_and_values(r.json())
        assert not keys & {"case", "i1", "i2", "utilities", "t_C1", "t_C2", "case_name"}, (r.request.url, keys)
        assert case not in values and 0.6 not in values, (r.request.url, values)
    explained = [r.json()["turn"]["robot_explains"] for r in seen[3:5]]
    assert explained[0] == "The blue cube was not in its place, so the robot took it off slot A."
    assert explained[1] in ("Your orange cube is in its place, so the robot passes its turn and lets you go on.",  # C2 waits
                            "Your orange cube is in its place, and the robot put the blue cube in its place, slot B.")
    # the experimenter sees all of it
    detail = client.get(f"/v1/admin/sessions/{sid}", headers=ADMIN).json()
    assert detail["case"] == case and detail["turns"][0]["utilities"] is not None
    if case == "C3":
        assert detail["i1"] == 0.6 and detail["turns"][0]["t_C1"] is not None


# -- the turn's deadline and retries ----------------------------------------------------------------
class Clock:
    def __init__(self, t: float = 1_000_000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def test_a_reload_keeps_the_turns_deadline(app, client):
    clock = app.state.study.clock = Clock()
    _, key, sid = participant(client, turn_limit_s=20)
    assert client.post(f"/v1/sessions/{sid}/start", headers=key).json()["turn_time_left_s"] == 20.0
    clock.t += 12
    again = client.post(f"/v1/sessions/{sid}/start", headers=key).json()  # a reload of the page
    assert again["turn_time_left_s"] == pytest.approx(8.0) and again["resumes"] == 1
    assert client.get(f"/v1/sessions/{sid}", headers=key).json()["turn_time_left_s"] == pytest.approx(8.0)
    clock.t += 30
    assert client.post(f"/v1/sessions/{sid}/start", headers=key).json()["turn_time_left_s"] == 0.0
    late = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "orange", "slot": "A"}, headers=key).json()
    assert late["turn"]["human_action"] == "w" and late["turn"]["timed_out"] is True
    assert late["turn"]["robot_explains"].startswith("Time was up, so your turn passed.")


def test_the_same_turn_sent_again_gets_the_same_answer_and_another_move_is_refused(app, client):
    _, key, sid = participant(client)
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    first = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "blue", "slot": "A"}, headers=key)
    again = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "blue", "slot": "A"}, headers=key)
    assert first.status_code == again.status_code == 200
    assert first.json()["turn"] == again.json()["turn"] and (first.json()["replayed"], again.json()["replayed"]) == (False, True)
    before = snapshot(app)
    other = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "pass": True}, headers=key)
    assert other.status_code == 409 and "already recorded with another move" in other.json()["detail"]
    assert snapshot(app) == before and len(before["turns"]) == 1


# -- strict validation --------------------------------------------------------------------------------
@pytest.mark.parametrize("body, message", [
    ({"turn": 1, "pass": "yes"}, "pass: Input should be a valid boolean (got 'yes')"),
    ({"turn": 1, "pass": 1}, "pass: Input should be a valid boolean (got 1)"),
    ({"turn": "1", "pass": True}, "turn: Input should be a valid integer (got '1')"),
    ({"turn": True, "pass": True}, "turn: Input should be a valid integer (got True)"),
    ({"turn": 1.0, "pass": True}, "turn: Input should be a valid integer"),
    ({"turn": 0, "pass": True}, "turn: Input should be greater than or equal to 1"),
    ({"turn": 1, "timeout": "true"}, "timeout: Input should be a valid boolean"),
    ({"turn": 1, "cube": 7, "slot": "A"}, "cube: Input should be a valid string (got 7)"),
    ({"turn": 1, "cube": "b" * 65, "slot": "A"}, "cube: String should have at most 64 characters"),
    ({"turn": 1, "pass": True, "client_duration_s": "3"}, "client_duration_s: Input should be a valid number"),
])
def test_turns_are_validated_strictly(client, app, body, message):
    _, key, sid = participant(client)
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    before = snapshot(app)
    r = client.post(f"/v1/sessions/{sid}/turns", json=body, headers=key)
    assert r.status_code == 422 and message in r.json()["detail"], r.text
    assert snapshot(app) == before


@pytest.mark.parametrize("body, message", [
    ({"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": True, "w": 0.2, "b": 0.0}}}, "humans.human.g: Input should be a valid number (got True)"),
    ({"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": "0.6", "w": 0.2, "b": 0.2}}}, "humans.human.g: Input should be a valid number (got '0.6')"),
    ({"metrics": "C2", "given": {"human": True}}, "given.human: Input should be a valid string"),
    ({"metrics": "C2", "given": {f"a{k}": "g" for k in range(20)}}, "given: Dictionary should have at most 16 items"),
    ({"metrics": "C2", "given": {"human": "g"}, "parameters": {"human_times": ["20", 0, 20]}}, "times"),
])
def test_decisions_are_validated_strictly(client, body, message):
    r = client.post("/v1/decide", json=body)
    assert r.status_code == 422 and message in r.json()["detail"], r.text


def test_a_body_that_is_not_json_is_refused_without_echoing_it(client):
    body = b"metrics=C2&human=g&" + b"x" * 60_000
    for ctype in ("text/plain", "application/x-www-form-urlencoded", None):
        headers = {} if ctype is None else {"Content-Type": ctype}
        r = client.post("/v1/decide", content=body, headers=headers)
        assert r.status_code == 415, r.text
        assert len(r.content) < 300 and b"xxxx" not in r.content
        assert "must be JSON" in r.json()["detail"]
    # a JSON body that is not an object: the message shows the value shortened
    r = client.post("/v1/decide", content=json.dumps("y" * 60_000), headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and len(r.content) < 400, r.text


# -- headers and tokens ----------------------------------------------------------------------------
def test_every_answer_carries_the_security_headers(client):
    answers = [client.get("/"), client.head("/"), client.get("/experimenter"), client.get("/static/participant.js"),
               client.get("/healthz"), client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "g"}}),
               client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "g"}}),  # from the answer cache
               client.get("/v1/me"), client.get("/v1/admin/sessions"),
               client.post("/v1/decide", content=b"x" * 70_000, headers={"Content-Type": "application/json"})]
    for r in answers:
        csp = r.headers.get("content-security-policy", "")
        assert "frame-ancestors 'none'" in csp and "script-src 'self'" in csp and "default-src 'none'" in csp, (r.url, r.headers)
        assert r.headers.get("x-content-type-options") == "nosniff" and r.headers.get("x-frame-options") == "DENY"
    assert [r.status_code for r in answers[-4:]] == [200, 404, 401, 413]


def test_head_of_the_pages_answers(client):
    for path in ("/", "/experimenter", "/healthz"):
        r = client.head(path)
        assert r.status_code == 200 and r.content == b"", path


@pytest.mark.parametrize("header, status", [
    (f"Bearer {TOKEN}", 200), (f"bearer {TOKEN}", 200), (f"BEARER {TOKEN}", 200), (f"Bearer   {TOKEN}  ", 200),
    (TOKEN, 401), (f"Basic {TOKEN}", 401), (f"Token {TOKEN}", 401), ("Bearer", 401), (f"Bearer {TOKEN}x", 401),
    (f"Bearer {TOKEN[:-1]}", 401), ("", 401),
])
def test_only_a_bearer_token_is_accepted(client, header, status):
    r = client.get("/v1/admin/sessions", headers={"Authorization": header})
    assert r.status_code == status, (header, r.text)
    if status == 401:
        assert r.headers["www-authenticate"] == "Bearer"


def test_experimenter_tokens_shorter_than_16_characters_are_refused(tmp_path):
    from hrcopt.errors import HrcoptError

    with pytest.raises(HrcoptError, match="at least 16 characters, got 15"):
        create_app(tmp_path / "s.sqlite", "x" * 15)
    assert not (tmp_path / "s.sqlite").exists()
    assert len(create_app(tmp_path / "s.sqlite").state.token) >= 16  # the random one
    create_app(tmp_path / "t.sqlite", "x" * 16)


# -- the database: locked, read-only, damaged --------------------------------------------------------
LOCK_HOLDER = """
import sqlite3, sys
con = sqlite3.connect(sys.argv[1], isolation_level=None)
con.execute("BEGIN EXCLUSIVE")
con.execute("UPDATE meta SET value = value")
print("locked", flush=True)
sys.stdin.readline()
con.execute("ROLLBACK")
"""


def test_a_database_locked_by_another_process_gets_a_json_503_within_a_second(app, client, tmp_path):
    import subprocess
    import sys
    import time

    _, key, sid = participant(client)
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    before = snapshot(app)
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(tmp_path / "study.sqlite")],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        writes = [("POST", f"/v1/sessions/{sid}/turns", {"json": {"turn": 1, "pass": True}, "headers": key}),
                  ("POST", "/v1/admin/participants", {"json": {}, "headers": ADMIN})] * 3
        for method, path, kw in writes:
            t0 = time.monotonic()
            r = client.request(method, path, **kw)
            assert time.monotonic() - t0 < 1.0, path
            assert r.status_code == 503 and r.headers["content-type"] == "application/json", (path, r.text)
            assert "locked by another process" in r.json()["detail"] and "retry" in r.json()["detail"]
            assert r.headers["retry-after"] == "1"
        t0 = time.monotonic()
        health = client.get("/healthz")
        assert time.monotonic() - t0 < 1.0
        assert health.status_code == 200 and health.json()["database"]["writable"] is False
        assert "locked by another process" in health.json()["database"]["reason"]
        decision = client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "b"}, "parameters": {"robot_times": [61, 20, 61]}})
        assert decision.status_code == 200 and decision.json()["action"] == "c"
        # reads go on (WAL): the participant's page and the experimenter's lists
        for path, headers in ((f"/v1/sessions/{sid}", key), ("/v1/admin/sessions", ADMIN)):
            t0 = time.monotonic()
            assert client.get(path, headers=headers).status_code == 200 and time.monotonic() - t0 < 1.0
    finally:
        holder.communicate("\n", timeout=10)
    assert snapshot(app) == before  # nothing was half-done
    r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "pass": True}, headers=key)
    assert r.status_code == 200 and client.get("/healthz").json()["database"]["writable"] is True


def test_an_archived_read_only_database_can_be_read_and_never_written(tmp_path, make_read_only):
    folder = tmp_path / "archive"
    folder.mkdir()
    app = create_app(folder / "study.sqlite", TOKEN, robot_delay_s=0.0)
    client = TestClient(app)
    doc, key, sid = participant(client)
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "blue", "slot": "A"}, headers=key)
    app.state.store.close()
    make_read_only(folder)
    archived = TestClient(create_app(folder / "study.sqlite", TOKEN, robot_delay_s=0.0))
    health = archived.get("/healthz").json()["database"]
    assert health["writable"] is False and "read-only" in health["reason"]
    listed = archived.get("/v1/admin/sessions", headers=ADMIN)
    assert listed.status_code == 200 and [s["id"] for s in listed.json()] == [sid]
    turns = archived.get("/v1/admin/export/turns.csv", headers=ADMIN)
    assert turns.status_code == 200 and len(turns.text.strip().splitlines()) == 2
    assert archived.get(f"/v1/sessions/{sid}", headers=key).json()["next_turn"] == 2
    for r in (archived.post("/v1/admin/participants", json={}, headers=ADMIN),
              archived.post(f"/v1/sessions/{sid}/turns", json={"turn": 2, "pass": True}, headers=key)):
        assert r.status_code == 503 and "read-only" in r.json()["detail"], r.text
    assert sorted(p.name for p in folder.iterdir()) == ["study.sqlite"]


def test_a_database_damaged_while_serving_gives_one_clear_503(app, client, tmp_path):
    import sqlite3

    for _ in range(20):
        participant(client)
    db = tmp_path / "study.sqlite"
    con = sqlite3.connect(db)
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.close()
    size = db.stat().st_size
    with db.open("r+b") as fh:  # keep the header, damage every page after the first
        fh.seek(4096)
        fh.write(bytes(range(256)) * ((size - 4096) // 256))
    for method, path in (("GET", "/v1/admin/sessions"), ("GET", "/v1/admin/participants"), ("GET", "/v1/admin/report"),
                         ("GET", "/v1/admin/export/turns.csv"), ("POST", "/v1/admin/participants")):
        r = client.request(method, path, json={} if method == "POST" else None, headers=ADMIN)
        assert r.status_code == 503 and r.headers["content-type"] == "application/json", (path, r.text)
        assert r.json()["detail"] == ("the study database 'study.sqlite' is damaged or not a study database "
                                      "(database disk image is malformed)"), r.text
    assert client.post("/v1/decide", json={"metrics": "C1", "given": {"human": "g"}}).status_code == 200


# -- exports ------------------------------------------------------------------------------------------
def test_the_participants_table_leaves_out_access_keys_unless_asked(client):
    doc, _, _ = participant(client)
    plain = client.get("/v1/admin/export/participants.csv", headers=ADMIN).text
    assert "access_key" not in plain and doc["access_key"] not in plain and doc["id"] in plain
    with_keys = client.get("/v1/admin/export/participants.csv?access_keys=true", headers=ADMIN).text
    assert with_keys.splitlines()[0].startswith("id,access_key,") and doc["access_key"] in with_keys


def test_the_experimenter_lists_are_paged(client):
    for _ in range(7):
        participant(client)
    r = client.get("/v1/admin/participants?limit=3&offset=5", headers=ADMIN)
    everyone = client.get("/v1/admin/participants", headers=ADMIN).json()
    assert r.status_code == 200 and r.headers["x-total-count"] == "7" and r.json() == everyone[5:8]
    sessions = client.get("/v1/admin/sessions?limit=2", headers=ADMIN)
    assert len(sessions.json()) == 2 and sessions.headers["x-total-count"] == "7"
    bad = client.get("/v1/admin/sessions?limit=0", headers=ADMIN)
    assert bad.status_code == 422 and "limit: Input should be greater than or equal to 1" in bad.json()["detail"]


# -- the OpenAPI description --------------------------------------------------------------------------
def test_the_openapi_description_is_true_to_the_errors(client):
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert "HTTPValidationError" not in schemas and schemas["ErrorOut"]["required"] == ["detail"]
    expected = {
        ("post", "/v1/decide"): {"200", "400", "413", "415", "422"},
        ("post", "/v1/sessions/{session_id}/turns"): {"200", "400", "404", "409", "413", "415", "422", "503"},
        ("post", "/v1/sessions/{session_id}/start"): {"200", "404", "409", "413", "415", "503"},
        ("get", "/v1/me"): {"200", "404", "503"},
        ("post", "/v1/admin/participants"): {"201", "400", "401", "413", "415", "422", "503"},
        ("get", "/v1/admin/export/{name}"): {"200", "401", "404", "422", "503"},
        ("get", "/healthz"): {"200"},
    }
    for (method, path), statuses in expected.items():
        responses = spec["paths"][path][method]["responses"]
        assert set(responses) == statuses, (method, path, set(responses))
        for status, answer in responses.items():
            if status[0] in "45":
                assert answer["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/ErrorOut"}
    # the participant's answers have no field for the condition
    for name in ("SessionState", "ParticipantSession", "TurnView", "MeOut"):
        assert not set(schemas[name]["properties"]) & {"case", "i1", "i2", "utilities", "t_C1", "t_C2"}, name


def test_decide_serves_a_scenario_files_task(tmp_path):
    """``hrcopt serve --scenario FILE``: the file's task is registered by its name."""
    from fastapi.testclient import TestClient

    from hrcopt.scenario import SCENARIO_DIR

    app = create_app(tmp_path / "s.sqlite", "t" * 20, scenarios=[SCENARIO_DIR / "assembly_c2.toml"])
    with TestClient(app) as client:
        r = client.post("/v1/decide", json={"task": "assembly-c2", "metrics": "C2", "given": {"human": "g"}})
        assert r.status_code == 200, r.text
        assert (r.json()["agent"], r.json()["action"]) == ("robot", "w")


def test_decide_answers_for_the_metric_set_registered_now(client):
    # The same body before and after register_metric_set(..., replace=True): the body's bytes
    # are the same, the metric set they name is not.
    from hrcopt.core import MetricSet
    from hrcopt.metrics import C1, C2, METRIC_SETS, register_metric_set

    body = {"metrics": "mine", "given": {"human": "g"}, "parameters": STUDY}
    spaced = json.dumps(body, indent=2)  # another body of the same inputs (the decision table's path)
    register_metric_set(MetricSet("mine", C1.terms))
    try:
        assert client.post("/v1/decide", json=body).json()["action"] == "g"
        assert client.post("/v1/decide", json=body).json()["action"] == "g"  # from the body cache
        register_metric_set(MetricSet("mine", C2.terms), replace=True)
        assert client.post("/v1/decide", json=body).json()["action"] == "w"
        assert client.post("/v1/decide", content=spaced, headers={"Content-Type": "application/json"}).json()["action"] == "w"
    finally:
        METRIC_SETS.unregister("mine") if "mine" in METRIC_SETS else None


def test_decide_answers_for_the_task_registered_now(client):
    from hrcopt.tasks import TASKS, get_task, register_task

    body = {"task": "mine", "metrics": "C1", "given": {"human": "g"}}
    register_task("mine", lambda **p: get_task("assembly", human_times=[20, 0, 20], robot_times=[60, 20, 60]))
    try:
        first = client.post("/v1/decide", json=body).json()
        assert first["utilities"]["g"] == pytest.approx(80 / 60)  # Eq. 12: t / t_g, t = 20 + 60 s
        register_task("mine", lambda **p: get_task("assembly", human_times=[20, 0, 20], robot_times=[30, 20, 30]), replace=True)
        assert client.post("/v1/decide", json=body).json()["utilities"]["g"] == pytest.approx(50 / 30)
    finally:
        TASKS.unregister("mine") if "mine" in TASKS else None


# -- inputs the model cannot compute with, and no answer that is not JSON ------------------------------
TINY = [5e-324, 20, 60]  # Eq. 12 divides by the robot's time: 1 / 5e-324 is infinite


def test_durations_the_model_cannot_compute_with_are_refused_with_the_field_and_the_range(client, app):
    before = snapshot(app)
    message = "robot time of 'g' must be 0 or between 0.001 and 1e+06 s, got 5e-324"
    r = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-2"], "robot_times": TINY}, headers=ADMIN)
    assert r.status_code == 422 and r.json()["detail"] == message
    assert snapshot(app) == before
    r = client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "g"}, "parameters": {"robot_times": TINY}})
    assert r.status_code == 422 and r.json()["detail"] == message and b"Infinity" not in r.content
    r = client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "g"}, "parameters": {"human_times": [20, 2e6, 20]}})
    assert r.status_code == 422 and r.json()["detail"] == "human time of 'w' must be 0 or between 0.001 and 1e+06 s, got 2000000.0"
    # the bounds themselves are computed with: a millisecond and a million seconds
    r = client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "b"}, "parameters": {"robot_times": [1e-3, 0, 1e6]}})
    assert r.status_code == 200 and all(math.isfinite(u) for u in r.json()["utilities"].values())


def test_a_stored_session_the_model_cannot_play_answers_a_json_409_never_a_500(tmp_path):
    """A session stored with such durations (by an older hrcopt) is refused with a sentence on
    every endpoint, with the security headers; nothing is recorded."""
    import sqlite3

    app = create_app(tmp_path / "study.sqlite", TOKEN, robot_delay_s=0.0)
    client = TestClient(app, raise_server_exceptions=False)
    _, key, sid = participant(client)
    assert client.post(f"/v1/sessions/{sid}/start", headers=key).status_code == 200
    with sqlite3.connect(tmp_path / "study.sqlite") as con:
        con.execute("UPDATE sessions SET robot_times = ? WHERE id = ?", (json.dumps(TINY), sid))
    answers = [client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "blue", "slot": "A"}, headers=key),
               client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "pass": True}, headers=key),
               client.get(f"/v1/sessions/{sid}", headers=key), client.post(f"/v1/sessions/{sid}/start", headers=key),
               client.get(f"/v1/admin/sessions/{sid}", headers=ADMIN)]
    for r in answers:
        assert r.status_code == 409 and r.headers["content-type"] == "application/json", r.text
        assert r.json()["detail"].startswith(f"session {sid} cannot be played: its stored setting is refused (robot time of 'g'")
        assert r.headers["x-frame-options"] == "DENY" and "default-src 'none'" in r.headers["content-security-policy"]
    assert app.state.store.turns(sid) == []


def test_an_unexpected_error_is_a_json_500_with_the_security_headers(tmp_path):
    from hrcopt.tasks import TASKS, register_task

    def broken(**parameters):
        raise RuntimeError("a bug in a user's task")

    register_task("broken", broken)
    try:
        client = TestClient(create_app(tmp_path / "study.sqlite", TOKEN), raise_server_exceptions=False)
        r = client.post("/v1/decide", json={"task": "broken", "metrics": "C2", "given": {}})
    finally:
        TASKS.unregister("broken")
    assert r.status_code == 500 and r.headers["content-type"] == "application/json"
    assert r.json()["detail"].startswith("internal error of the study service (RuntimeError)") and "a bug" not in r.text
    assert r.headers["x-frame-options"] == "DENY" and "default-src 'none'" in r.headers["content-security-policy"]


# -- the server is the clock ----------------------------------------------------------------------------
def test_the_server_is_the_clock_of_timeouts_and_of_the_robots_delay(tmp_path):
    """A page's "timeout" before the stored deadline is refused; a move during the robot's
    delay (5 s) is refused, and the next one's duration is counted from when the answer
    showed; a reload during the delay says the turn starts later and has its whole limit."""
    app = create_app(tmp_path / "study.sqlite", TOKEN, robot_delay_s=5.0)
    client = TestClient(app)
    clock = app.state.study.clock = Clock()
    _, key, sid = participant(client, turn_limit_s=20)
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    clock.t += 0.1
    r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "timeout": True}, headers=key)
    assert r.status_code == 409 and r.json()["detail"].endswith("has 19.9 s left: its time is not up; nothing was recorded")
    clock.t += 3.4
    first = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 1, "cube": "blue", "slot": "A"}, headers=key).json()["turn"]
    assert (first["human_action"], first["timed_out"], first["human_duration_s"]) == ("b", False, pytest.approx(3.5))  # Table 3
    assert first["robot_shown_after_s"] == 5.0
    clock.t += 2.0  # the robot's answer shows in 3 s: a reload
    state = client.get(f"/v1/sessions/{sid}", headers=key).json()
    assert (state["turn_starts_in_s"], state["turn_time_left_s"]) == (pytest.approx(3.0), 20.0)
    r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 2, "cube": "orange", "slot": "A"}, headers=key)
    assert r.status_code == 409 and "turn 2 of session" in r.json()["detail"] and "starts in 3.0 s" in r.json()["detail"]
    assert len(app.state.store.turns(sid)) == 1
    clock.t += 3.0 + 1.25
    second = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 2, "cube": "orange", "slot": "A"}, headers=key).json()["turn"]
    assert second["human_duration_s"] == pytest.approx(1.25) and second["timed_out"] is False
    clock.t += 5.0 + 20.0  # a timeout at the deadline is the turn limit's pass
    third = client.post(f"/v1/sessions/{sid}/turns", json={"turn": 3, "timeout": True}, headers=key).json()["turn"]
    assert (third["human_action"], third["timed_out"], third["human_duration_s"]) == ("w", True, 20.0)


def test_a_receipt_keeps_the_time_a_move_was_received_and_fits_that_move_only(tmp_path):
    app = create_app(tmp_path / "study.sqlite", TOKEN, robot_delay_s=0.0)
    client = TestClient(app)
    clock = app.state.study.clock = Clock()
    _, key, sid = participant(client)
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    receipts = app.state.receipts
    from hrcopt.service.models import TurnIn

    move = {"turn": 1, "cube": "blue", "slot": "A"}
    receipt = receipts.make(sid, TurnIn(**move), clock.t + 0.4)
    clock.t += 30  # past the deadline: without the receipt a pass
    for other in ({"turn": 1, "cube": "orange", "slot": "A"}, {"turn": 1, "pass": True}):
        r = client.post(f"/v1/sessions/{sid}/turns", json={**other, "receipt": receipt}, headers=key)
        assert r.status_code == 422 and "receipt does not belong to this move" in r.json()["detail"]
    forged = receipt.replace(receipt.split(":")[0], repr(clock.t - 29.9))
    assert client.post(f"/v1/sessions/{sid}/turns", json={**move, "receipt": forged}, headers=key).status_code == 422
    r = client.post(f"/v1/sessions/{sid}/turns", json={**move, "receipt": receipt}, headers=key)
    assert r.status_code == 200 and r.json()["turn"]["human_duration_s"] == pytest.approx(0.4)
    assert r.json()["turn"]["timed_out"] is False


# -- a lab's server: secrets not cached, strict names, a full disk seen ----------------------------------
def test_secret_answers_are_not_stored_by_a_browser_or_a_proxy(client):
    doc, key, sid = participant(client)
    secret = [client.get("/v1/me", headers=key), client.get(f"/v1/sessions/{sid}", headers=key),
              client.get("/v1/admin/participants", headers=ADMIN),
              client.get("/v1/admin/export/participants.csv?access_keys=true", headers=ADMIN)]
    assert [r.status_code for r in secret] == [200, 200, 200, 200] and doc["access_key"] in secret[3].text
    assert all(r.headers["cache-control"] == "no-store" for r in secret)
    decision = client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "g"}})
    assert "cache-control" not in decision.headers  # a pure function of its request


def test_a_token_with_spaces_around_it_is_refused_before_the_server_starts(tmp_path):
    from hrcopt.errors import HrcoptError

    for token in (TOKEN + " ", "\t" + TOKEN, TOKEN + "\n"):
        with pytest.raises(HrcoptError, match="the experimenter token has spaces or line breaks around it"):
            create_app(tmp_path / "s.sqlite", token)
    assert not (tmp_path / "s.sqlite").exists()


@pytest.mark.parametrize("path, body, message", [
    ("/v1/admin/participants", {"case": "c2"}, "unknown metric set 'c2' (names are case-sensitive); expected one of C1, C2, C3"),
    ("/v1/admin/participants", {"case": "C2", "i1": 0.6, "i2": 0.2},
     "i1 and i2 are the human model of a robot that reads it (C3, Eq. 15); case C2 reads none: leave them out"),
    ("/v1/admin/participants", {"i1": 0.6, "i2": 0.2}, "case C2 reads none"),
    ("/v1/decide", {"metrics": "c2", "given": {"human": "g"}}, "unknown metric set 'c2' (names are case-sensitive)"),
    ("/v1/decide", {"metrics": "C2", "given": {"human": "g"}, "parameters": {"colour": "red"}},
     "task 'assembly' has no parameter 'colour'"),
])
def test_names_are_strict_and_messages_are_in_the_apis_words(client, app, path, body, message):
    before = snapshot(app)
    r = client.post(path, json=body, headers=ADMIN)
    assert r.status_code == 422 and message in r.json()["detail"], r.text
    assert "__init__" not in r.text and "keyword argument" not in r.text
    assert snapshot(app) == before


@pytest.mark.parametrize("value", ["yes", "1", "on", "True"])
def test_the_access_keys_switch_is_true_or_false_only(client, value):
    participant(client)
    r = client.get(f"/v1/admin/export/participants.csv?access_keys={value}", headers=ADMIN)
    assert r.status_code == 422 and r.json()["detail"] == f"invalid request: query.access_keys: Input should be 'true' or 'false' (got {value!r})"


FULL_DISK = """
import json, os, resource, signal, sys, warnings
warnings.simplefilter("ignore")
from fastapi.testclient import TestClient
from hrcopt.service import create_app
db, token = sys.argv[1], sys.argv[2]
admin = {"Authorization": f"Bearer {token}"}
client = TestClient(create_app(db, token))
assert client.post("/v1/admin/participants", json={"puzzles": ["puzzle-2"]}, headers=admin).status_code == 201
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG) as on a full disk
soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
resource.setrlimit(resource.RLIMIT_FSIZE, (max(os.path.getsize(db + s) for s in ("", "-wal")) + 4096, hard))
failed = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-2"]}, headers=admin)
full = client.get("/healthz").json()["database"]
resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))  # space again
again = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-2"]}, headers=admin).status_code
print(json.dumps({"failed": [failed.status_code, failed.json()["detail"]], "full": full, "again": again,
                  "after": client.get("/healthz").json()["database"]}))
"""


def test_healthz_says_the_database_cannot_be_written_after_a_write_failed_on_a_full_disk(tmp_path):
    """A full disk lets a transaction begin (the probe of /healthz) but not commit: after a
    failed write /healthz says so, until a write succeeds again. The disk is filled by a file
    size limit (RLIMIT_FSIZE) in a child process."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", FULL_DISK, str(tmp_path / "study.sqlite"), TOKEN], capture_output=True,
                         text=True, timeout=120, check=True)
    doc = json.loads(out.stdout)
    assert doc["failed"][0] == 503 and "cannot be used: disk I/O error" in doc["failed"][1]
    assert doc["full"]["writable"] is False and doc["full"]["reason"] == "the last write failed: " + doc["failed"][1]
    assert doc["again"] == 201 and doc["after"] == {"writable": True, "reason": None, "journal_mode": "wal"}
