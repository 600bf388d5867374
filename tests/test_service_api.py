"""The study service's API in-process: the robot's decision, the participant and experimenter
endpoints, and bad input to every endpoint (a 4xx with a clear message, nothing changed)."""

from __future__ import annotations

import json
import warnings

import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hrcopt.service import create_app
from hrcopt.tasks.assembly import Durations, robot

TOKEN = "experimenter-secret"
ADMIN = {"Authorization": f"Bearer {TOKEN}"}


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


@pytest.mark.parametrize("case", ["C1", "C2"])
@pytest.mark.parametrize("human", ["g", "w", "b"])
def test_decide_returns_the_assembly_robots_action_and_utilities(client, case, human):
    r = client.post("/v1/decide", json={"case": case, "human_action": human,
                                        "task": {"human_times": [20, 0, 20], "robot_times": [60, 20, 60]}})
    assert r.status_code == 200
    d = robot(case, Durations((20, 0, 20), (60, 20, 60))).decide(human)
    assert r.json() == {"case": case, "human_action": human, "robot_action": d.robot_action,
                        "utilities": pytest.approx(d.utilities), "t_C1": None, "t_C2": None}


def test_decide_c3_with_the_human_model_gives_t_c1_and_t_c2(client):
    # with a robot wait of 0 s, a reliable human makes C2 faster (Eq. 15): the robot yields
    r = client.post("/v1/decide", json={"case": "C3", "human_action": "g", "human_model": {"i1": 0.9, "i2": 0.05},
                                        "task": {"robot_times": [60, 0, 60]}})
    doc = r.json()
    assert r.status_code == 200 and doc["t_C2"] < doc["t_C1"] and doc["robot_action"] == "w"
    r = client.post("/v1/decide", json={"case": "C3", "human_action": "g", "human_model": {"i1": 0.2, "i2": 0.1},
                                        "task": {"robot_times": [60, 0, 60]}})
    assert r.json()["robot_action"] == "g"  # an error-prone human: C1's reactions


def test_the_openapi_description_documents_decide(client):
    spec = client.get("/openapi.json").json()
    assert "/v1/decide" in spec["paths"]
    assert "DecideIn" in spec["components"]["schemas"] and "DecideOut" in spec["components"]["schemas"]
    # no page that would make the browser fetch JavaScript from a CDN
    assert client.get("/docs").status_code == 404 and client.get("/redoc").status_code == 404


@pytest.mark.parametrize("body, status, message", [
    ({"case": "C9", "human_action": "g"}, 422, "unknown metric set 'C9'"),
    ({"case": "C2", "human_action": "x"}, 422, "human_action"),
    ({"case": "C2"}, 422, "human_action: Field required"),
    ({"case": "C3", "human_action": "g"}, 422, "reads t_C1, t_C2 (Eq. 15)"),
    ({"case": "C3", "human_action": "g", "human_model": {"i1": 1.5, "i2": 0}}, 422, "I1 must be a probability in [0, 1], got 1.5"),
    ({"case": "C3", "human_action": "g", "human_model": {"i1": 0.7, "i2": 0.6}}, 422, "I1 + I2 must be <= 1"),
    ({"case": "C3", "human_action": "g", "human_model": {"i1": -0.1, "i2": 0.6}}, 422, "I1 must be a probability"),
    ({"case": "C2", "human_action": "g", "task": {"human_times": [20, 0, -1]}}, 422, "must be"),
    ({"case": "C2", "human_action": "g", "task": {"robot_times": [0, 0, 60]}}, 422, "robot time of 'g' must be > 0"),
    ({"case": "C2", "human_action": "g", "extra": 1}, 422, "extra: Extra inputs are not permitted"),
    ([1, 2], 422, "invalid request"),
])
def test_decide_refuses_bad_input_with_a_clear_message(client, body, status, message):
    r = client.post("/v1/decide", json=body)
    assert r.status_code == status
    assert message in r.json()["detail"]


def test_malformed_json_and_a_1_mb_body_are_refused_and_the_server_keeps_serving(client, app):
    before = snapshot(app)
    r = client.post("/v1/decide", content=b'{"case": "C2", "human_action": ', headers={"Content-Type": "application/json"})
    assert r.status_code == 400 and r.json()["detail"].startswith("malformed JSON body")
    big = json.dumps({"case": "C2", "human_action": "g", "pad": "x" * (1 << 20)}).encode()
    for path in ("/v1/decide", "/v1/admin/participants"):
        r = client.post(path, content=big, headers={"Content-Type": "application/json", **ADMIN})
        assert r.status_code == 413 and "too large" in r.json()["detail"]

    def chunks():  # no Content-Length: the limit still applies while reading
        for _ in range(32):
            yield b"x" * 65536

    r = client.post("/v1/decide", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert snapshot(app) == before
    assert client.post("/v1/decide", json={"case": "C2", "human_action": "b"}).json()["robot_action"] == "c"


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
    r = client.post(f"/v1/sessions/{sid}/turns", json={"cube": "blue", "slot": "A"}, headers=key)
    assert r.status_code == 409 and "has not started" in r.json()["detail"]
    client.post(f"/v1/sessions/{sid}/start", headers=key)
    before = snapshot(app)
    bad = [
        ({"cube": "red", "slot": "A"}, key, sid, 422, "unknown cube 'red'"),
        ({"cube": "blue", "slot": "Q"}, key, sid, 422, "unknown slot 'Q'"),
        ({"cube": "blue"}, key, sid, 422, "needs a cube and a slot"),
        ({"pass": True, "cube": "blue", "slot": "A"}, key, sid, 422, "names no cube"),
        ({"turn": 5, "pass": True}, key, sid, 409, "turn 5 does not follow"),
        ({"pass": "maybe"}, key, sid, 422, "pass: Input should be a valid boolean"),
        ({"pass": True, "client_duration_s": -4}, key, sid, 422, "client_duration_s must be in"),
        ({"pass": True}, other_key, sid, 404, "no session"),     # another participant's session id
        ({"pass": True}, {}, sid, 404, "no session"),            # no key
        ({"pass": True}, key, "S-DOESNOTEXIST", 404, "no session"),
        ({"pass": True}, key, "../../etc", 404, "Not Found"),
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
    r = client.post(f"/v1/sessions/{sid}/turns", json={"pass": True}, headers=key)
    assert r.status_code == 409 and "is finished" in r.json()["detail"]
    assert client.post(f"/v1/sessions/{sid}/start", headers=key).status_code == 409
    assert snapshot(app) == done
    assert client.get("/healthz").json() == {"ok": True, "journal_mode": "wal"}


def test_pages_are_served(client):
    assert "participant.js" in client.get("/").text
    assert "experimenter.js" in client.get("/experimenter").text
    assert client.get("/static/participant.js").status_code == 200


def test_repeated_decisions_are_served_from_the_cache_with_the_same_answer(client, app):
    body = {"case": "C2", "human_action": "w", "task": {"robot_times": [60, 20, 60]}}
    first = client.post("/v1/decide", json=body)
    second = client.post("/v1/decide", json=body)
    assert first.status_code == second.status_code == 200
    assert first.content == second.content and first.headers["content-type"] == second.headers["content-type"]
    assert second.json()["robot_action"] == "g"
    for _ in range(2):  # an error is never cached: it is checked again and explained each time
        r = client.post("/v1/decide", json={"case": "C3", "human_action": "w"})
        assert r.status_code == 422 and "reads t_C1, t_C2 (Eq. 15)" in r.json()["detail"]
