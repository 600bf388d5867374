"""The participant and experimenter pages in a real headless Chromium (Debian's
/usr/bin/chromium through Playwright) against a real ``hrcopt serve``: a participant plays a
whole puzzle with the keyboard alone (access code, cubes, slots, the robot's answers, the turn
history), with legible labels on every cube and a visible focus; a turn left to the clock is a
pass and a reload keeps the turn's deadline; a server that goes away shows "connection lost,
retrying" and the turn is recorded once it is back; the experimenter page asks for a token,
clears it from the address bar, creates participants and pages its lists; a scenario task
served with --scenario is played on the participant page, recorded, exported, fitted,
predicted and reported, and the experimenter page creates its participants."""

from __future__ import annotations

import json
import re
import sqlite3
import time
from pathlib import Path

import httpx2
import pytest

from hrcopt.study.colours import contrast_ratio
from tests.service.conftest import ADMIN, TOKEN, free_port, start_server, stop_server

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed at /usr/bin/chromium "
                                                              "(apt-get install chromium; .ci/run installs it)")


@pytest.fixture
def server(tmp_path):
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0.5")
    state = {"proc": proc}
    yield f"http://127.0.0.1:{port}", db, port, state
    stop_server(state["proc"])


@pytest.fixture
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        yield b
        b.close()


def new_participant(base: str, **body) -> dict:
    r = httpx2.post(f"{base}/v1/admin/participants", json=body, headers=ADMIN)
    assert r.status_code == 201, r.text
    return r.json()


def expect():
    from playwright.sync_api import expect as playwright_expect

    return playwright_expect


def tab_to(page, selector: str, limit: int = 30) -> None:
    """Press Tab until the element matching ``selector`` has the focus."""
    for _ in range(limit):
        page.keyboard.press("Tab")
        if page.locator(f"{selector}:focus").count():
            return
    raise AssertionError(f"Tab never reached {selector}")


def rgb(css: str) -> str:
    r, g, b = (int(v) for v in re.findall(r"\d+", css)[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def place_with_keyboard(page, cube: str, slot: str) -> None:
    expect()(page.locator("body")).to_have_attribute("data-phase", "human", timeout=10_000)
    tab_to(page, f"#free [data-cube='{cube}']")
    page.keyboard.press("Enter")  # choose the cube: the focus moves to the first empty slot
    expect()(page.locator(f"#free [data-cube='{cube}']")).to_have_attribute("aria-pressed", "true")
    if not page.locator(f"#board [data-slot='{slot}']:focus").count():
        tab_to(page, f"#board [data-slot='{slot}']")
    page.keyboard.press("Space")


def first_turn(browser, base: str, participant: dict, init_script: str | None = None):
    """A new page of ``participant`` (its access key in the address, ``init_script`` run before
    the page's own) at the first turn of its first session: the overview shown, its start
    button (which has the focus) pressed with Enter."""
    page = browser.new_page()
    if init_script is not None:
        page.add_init_script(init_script)
    page.goto(f"{base}/#key={participant['access_key']}")
    expect()(page.locator("#overview")).to_be_visible()
    page.keyboard.press("Enter")
    expect()(page.locator("body")).to_have_attribute("data-phase", "human", timeout=10_000)
    return page


def test_a_participant_plays_a_whole_puzzle_with_the_keyboard_only(server, browser, tmp_path):
    base, db, _, _ = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"])  # orange -> A, blue -> B
    page = browser.new_page()
    page.goto(f"{base}/")
    assert page.locator("meta[name='viewport']").count() == 1
    expect()(page.locator("#key")).to_be_focused()
    page.keyboard.type(p["access_key"])
    page.keyboard.press("Enter")  # Enter submits the access code
    expect()(page.locator("#overview")).to_be_visible()
    assert "puzzle-2" in page.inner_text("#protocol")
    expect()(page.locator("#start")).to_be_focused()
    page.keyboard.press("Enter")
    expect()(page.locator("#game")).to_be_visible()
    assert page.inner_text("#puzzle-name") == "Puzzle two (2 cubes)"
    # the cubes and the slots are buttons with names a screen reader says
    assert page.get_by_role("button", name="orange cube").count() == 1 and page.get_by_role("button", name="slot A, empty").count() == 1
    for cube in page.locator("#free .cube").all():  # WCAG AA contrast of the label on the cube
        colours = cube.evaluate("e => [getComputedStyle(e).color, getComputedStyle(e).backgroundColor]")
        assert contrast_ratio(rgb(colours[0]), rgb(colours[1])) >= 4.5, colours
    tab_to(page, "#free [data-cube='blue']")
    assert page.locator(":focus").evaluate("e => getComputedStyle(e).outlineStyle") != "none"  # a visible focus
    page.keyboard.press("Shift+Tab")

    place_with_keyboard(page, "blue", "A")  # an error: the robot corrects it
    says = "The blue cube was not in its place, so the robot took it off slot A."
    expect()(page.locator("#robot-says")).to_have_text(says, timeout=10_000)
    # the words fit the board on the screen: the cube is already off the board
    assert page.locator("#board .slot.filled").count() == 0 and page.locator("#free .cube").count() == 2
    expect()(page.locator("body")).to_have_attribute("data-phase", "human")
    assert page.inner_text("#task-time") == "80"
    assert 15 <= int(page.inner_text("#clock").split()[0]) <= 20

    place_with_keyboard(page, "orange", "A")  # good: the robot (C2) passes
    expect()(page.locator("#robot-says")).to_have_text(
        "Your orange cube is in its place, so the robot passes its turn and lets you go on.", timeout=10_000)
    assert page.locator("#board [data-slot='A'] [data-cube='orange']").count() == 1
    assert page.locator("#history li").all_inner_texts() == [
        f"Turn 1: You put the blue cube in slot A. {says}",
        "Turn 2: You put the orange cube in slot A. Your orange cube is in its place, so the robot passes its turn and lets you go on.",
    ]
    expect()(page.locator("body")).to_have_attribute("data-phase", "human")
    assert page.inner_text("#task-time") == "120"

    place_with_keyboard(page, "blue", "B")  # completes the puzzle
    expect()(page.locator("#done")).to_be_visible(timeout=10_000)
    assert page.inner_text("#done-time") == "140" and page.inner_text("#done-turns") == "3 turns"
    expect()(page.locator("#next")).to_be_focused()
    page.keyboard.press("Enter")
    expect()(page.locator("#all-done")).to_be_visible()

    con = sqlite3.connect(db)
    rows = con.execute("SELECT k, human_action, human_cube, human_slot, robot_action, robot_says, iteration_time_s, "
                       "human_duration_s, client_duration_s, robot_shown_after_s FROM turns ORDER BY k").fetchall()
    status = con.execute("SELECT status, finished_at IS NOT NULL FROM sessions").fetchone()
    con.close()
    assert [r[:7] for r in rows] == [
        (1, "b", "blue", "A", "c", "Take the blue cube off slot A.", 80.0),
        (2, "g", "orange", "A", "w", "I pass my turn.", 40.0),
        (3, "g", "blue", "B", None, None, 20.0),
    ]
    assert all(0 <= r[7] < 20 and r[8] is not None for r in rows)
    assert [r[9] for r in rows] == [0.5, 0.5, 0.0]
    assert status == ("finished", 1)

    from hrcopt.cli.main import run_app

    out = tmp_path / "report"
    assert run_app(["study", "report", "--db", str(db), "--out", str(out)]) == 0
    sessions = (out / "sessions.csv").read_text().splitlines()
    totals = dict(zip(sessions[0].split(","), sessions[1].split(",")))
    assert (totals["human_actions"], totals["measured_total_s"], totals["deduced_total_s"]) == ("bgg", "140.0", "160.0")


@pytest.mark.slow
def test_a_turn_left_to_the_clock_is_a_pass_and_a_reload_keeps_the_deadline(server, browser):
    base, db, _, _ = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"], turn_limit_s=3)
    page = browser.new_page()
    page.goto(f"{base}/#key={p['access_key']}")
    expect()(page.locator("#overview")).to_be_visible()
    assert "#key" not in page.url  # the access code is taken out of the address bar
    page.keyboard.press("Enter")  # the start button has the focus
    # nobody plays: after 3 s the turn passes and the robot (after w: good) places a cube
    expect()(page.locator("#robot-says")).to_have_text(
        "Time was up, so your turn passed. The robot put the orange cube in its place, slot A.", timeout=10_000)
    time.sleep(1.5)  # of the second turn's 3 s
    page.reload()  # the session resumes where it was, with the turn's deadline kept
    expect()(page.locator("body")).to_have_attribute("data-phase", "human")
    assert int(page.inner_text("#clock").split()[0]) <= 2  # not 3 again
    expect()(page.locator("#board [data-slot='A'] [data-cube='orange']")).to_have_count(1)
    expect()(page.locator("#history li")).to_have_count(2, timeout=10_000)  # the second turn ran out too
    con = sqlite3.connect(db)
    rows = con.execute("SELECT human_action, timed_out, human_duration_s, robot_action FROM turns ORDER BY k").fetchall()
    resumes = con.execute("SELECT resumes FROM sessions").fetchone()[0]
    con.close()
    assert rows[0] == ("w", 1, 3.0, "g") and rows[1][:2] == ("w", 1)
    assert resumes == 1


@pytest.mark.slow
def test_a_server_that_goes_away_shows_connection_lost_and_the_turn_is_kept(server, browser):
    base, db, port, state = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"], turn_limit_s=120)
    page = first_turn(browser, base, p)
    stop_server(state["proc"])  # the server goes away during the participant's turn
    before = int(page.inner_text("#clock").split()[0])
    time.sleep(2.2)
    assert int(page.inner_text("#clock").split()[0]) <= before - 2  # the clock keeps running
    place_with_keyboard(page, "blue", "A")
    expect()(page.locator("#connection")).to_have_text("Connection lost, retrying…", timeout=10_000)
    assert "Failed to fetch" not in page.inner_text("body")
    state["proc"] = start_server(db, port, "--robot-delay", "0.5")
    expect()(page.locator("#robot-says")).to_have_text("The blue cube was not in its place, so the robot took it off slot A.",
                                                       timeout=20_000)
    expect()(page.locator("#connection")).to_be_hidden()
    con = sqlite3.connect(db)
    rows = con.execute("SELECT k, human_action, human_cube FROM turns").fetchall()
    con.close()
    assert rows == [(1, "b", "blue")]  # recorded once, however often the page retried


def test_the_experimenter_page_asks_for_the_token_creates_participants_and_pages(server, browser):
    base, _, _, _ = server
    page = browser.new_page()
    page.goto(f"{base}/experimenter")
    assert page.locator("meta[name='viewport']").count() == 1
    expect()(page.locator("#auth")).to_be_visible()
    expect()(page.locator("#work")).to_be_hidden()  # nothing else without a token
    expect()(page.locator("#token")).to_be_focused()
    page.keyboard.type("a-wrong-token-of-some-length")
    page.keyboard.press("Enter")
    expect()(page.locator("#auth-error")).to_contain_text("experimenter token missing or wrong")
    expect()(page.locator("#work")).to_be_hidden()
    for _ in range(11):
        new_participant(base, puzzles=["puzzle-2"])
    page.goto(f"{base}/experimenter#token={TOKEN}")
    page.reload()
    expect()(page.locator("#auth-state")).to_have_text("token accepted")
    assert "#token" not in page.url  # the token is taken out of the address bar
    expect()(page.locator("#page")).to_have_text("page 1 of 2 (11 participants)")
    assert page.locator("#sessions tr").count() == 10
    page.click("#next")
    expect()(page.locator("#page")).to_have_text("page 2 of 2 (11 participants)")
    assert page.locator("#sessions tr").count() == 1
    page.select_option("#case", "C3")
    page.fill("#i1", "0.6")
    page.fill("#i2", "0.2")
    page.click("#create")
    expect()(page.locator("#created")).to_contain_text("Participant P-")
    expect()(page.locator("#sessions tr")).to_have_count(6)  # the new one's five sessions, with the one before on page 2
    text = page.inner_text("#sessions")
    assert "training-1" in text and "C3 (0.6, 0.2)" in text
    listed = httpx2.get(f"{base}/v1/admin/participants?offset=11", headers=ADMIN).json()
    assert len(listed) == 1 and [s["kind"] for s in listed[0]["sessions"]] == ["training"] * 2 + ["study"] * 3


HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


@pytest.fixture
def task_server(tmp_path):
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0.3", "--scenario", str(HANDOVER))
    yield f"http://127.0.0.1:{port}", db
    stop_server(proc)


def choose_with_keyboard(page, action: str) -> None:
    expect()(page.locator("body")).to_have_attribute("data-phase", "human", timeout=10_000)
    tab_to(page, f"#actions [data-action='{action}']")
    page.keyboard.press("Enter")


@pytest.mark.slow
def test_a_participant_plays_a_scenario_task_recorded_exported_fitted_predicted_and_reported(task_server, browser, tmp_path):
    base, db = task_server
    p = new_participant(base, task="handover", sessions=1)  # the file's metric set: fast
    page = browser.new_page()
    page.goto(f"{base}/#key={p['access_key']}")
    expect()(page.locator("#overview")).to_be_visible()
    assert "handover" in page.inner_text("#protocol") and page.inner_text("#start") == "Start the next task"
    page.keyboard.press("Enter")
    expect()(page.locator("#game")).to_be_visible()
    expect()(page.locator("#task-view")).to_be_visible()
    expect()(page.locator("#puzzle-view")).to_be_hidden()
    assert page.inner_text("#puzzle-name") == "handover (3 to do)"
    assert page.locator("#actions button").all_inner_texts() == ["fasten a part", "wait", "drop a part"]  # the file's descriptions
    expect()(page.locator("#task-progress")).to_have_text("Done: 0 of 3")
    assert page.locator("#task-flags li").all_inner_texts() == ["tool ready: no", "misaligned: no"]

    choose_with_keyboard(page, "drop")  # an error: the cobot may only fix it (the file's [task.legal])
    expect()(page.locator("#robot-says")).to_have_text(
        "After your action (drop a part), the cobot chose to realign the dropped part.", timeout=10_000)
    choose_with_keyboard(page, "fasten")  # under "fast" the slower cobot does not interfere
    expect()(page.locator("#robot-says")).to_have_text("After your action (fasten a part), the cobot chose to wait.", timeout=10_000)
    expect()(page.locator("#task-progress")).to_have_text("Done: 1 of 3")
    choose_with_keyboard(page, "wait")
    expect()(page.locator("#robot-says")).to_have_text("After your action (wait), the cobot chose to fasten the next part.",
                                                       timeout=10_000)
    expect()(page.locator("#task-progress")).to_have_text("Done: 2 of 3")
    assert page.locator("#history li").all_inner_texts()[-1] == \
        "Turn 3: You chose to wait. After your action (wait), the cobot chose to fasten the next part."
    choose_with_keyboard(page, "fasten")  # the last part: the task is complete, the cobot does not act
    expect()(page.locator("#done")).to_be_visible(timeout=10_000)
    assert page.inner_text("#done-title") == "Task complete!"
    assert page.inner_text("#done-time") == "70" and page.inner_text("#done-turns") == "4 turns"  # 10+15, 10+0, 0+25, 10

    con = sqlite3.connect(db)
    rows = con.execute("SELECT k, human_action, robot_action, robot_says, iteration_time_s, human_legal, state_after FROM turns "
                       "ORDER BY k").fetchall()
    session = con.execute("SELECT task, case_name, status, state, humans FROM sessions").fetchone()
    con.close()
    assert [r[:5] for r in rows] == [(1, "drop", "fix", "I realign the dropped part.", 25.0), (2, "fasten", "wait", "I wait.", 10.0),
                                     (3, "wait", "help", "I fasten the next part.", 25.0), (4, "fasten", None, None, 10.0)]
    assert {r[5] for r in rows} == {'["fasten","wait","drop"]'}
    assert [r[6] for r in rows] == [f'{{"done":{k},"tool_ready":false,"misaligned":false}}' for k in range(4)]
    assert session[:4] == ("handover", "fast", "finished", '{"done":3,"tool_ready":false,"misaligned":false}')
    assert session[4] == '{"worker":{"fasten":0.6,"wait":0.25,"drop":0.15}}'  # the robot's model: the file's behaviour

    from hrcopt.cli.main import run_app

    assert run_app(["study", "export", "--db", str(db), "--out", str(tmp_path / "data"), "--format", "csv"]) == 0
    turns = (tmp_path / "data" / "turns.csv").read_text().splitlines()
    assert len(turns) == 5 and "human_legal" in turns[0]
    assert run_app(["study", "fit", "--db", str(db), "--out", str(tmp_path / "fit"), "--bootstrap", "5", "--no-figures"]) == 0
    model = json.loads((tmp_path / "fit" / "model.json").read_text())
    assert model["task"] == "handover" and model["human"] == "worker" and model["actions"] == ["fasten", "wait", "drop"]
    assert model["participants"][0]["counts"] == {"fasten": 2, "wait": 1, "drop": 1}
    out = tmp_path / "predict"
    assert run_app(["study", "predict", "--model", str(tmp_path / "fit" / "model.json"), "--scenario", str(HANDOVER),
                    "--metrics", "plain,fast,optimal", "--draws", "3", "--per-draw", "2", "--out", str(out)]) == 0
    predicted = json.loads((out / "predict.json").read_text())
    assert [(r["puzzle"], r["robot"]) for r in predicted["rows"]] == [("handover", "plain"), ("handover", "fast"),
                                                                      ("handover", "optimal")]
    assert all(r["time_s"] > 0 for r in predicted["rows"])
    # Table 3 of the task: the same actions under C1, which helps whenever it can (fix 25 s,
    # fasten + help 35 s, wait + help 25 s: done in three iterations)
    assert run_app(["study", "report", "--db", str(db), "--out", str(tmp_path / "report"), "--scenario", str(HANDOVER)]) == 0
    sessions = (tmp_path / "report" / "sessions.csv").read_text().splitlines()
    totals = dict(zip(sessions[0].split(","), sessions[1].split(",")))
    assert (totals["human_actions"], totals["measured_total_s"], totals["deduced_case"], totals["deduced_total_s"]) == \
        ("drop fasten wait fasten", "70.0", "C1", "85.0")


@pytest.mark.slow
def test_the_experimenter_page_creates_a_participant_of_a_served_task(task_server, browser):
    base, _ = task_server
    page = browser.new_page()
    page.goto(f"{base}/experimenter#token={TOKEN}")
    expect()(page.locator("#auth-state")).to_have_text("token accepted")
    expect()(page.locator("#task option")).to_have_count(2)  # the puzzles, the task of --scenario
    page.select_option("#task", "handover")
    assert page.locator("#case option").all_inner_texts() == ["plain", "fast", "shared", "C1", "C2", "C3"]
    assert page.input_value("#case") == "fast"  # the file's metric set
    expect()(page.locator("#puzzle-fields")).to_be_hidden()
    page.fill("#task-sessions", "2")
    page.click("#create")
    expect()(page.locator("#created")).to_contain_text("(handover, handover)")
    p = httpx2.get(f"{base}/v1/admin/participants", headers=ADMIN).json()[-1]
    assert [(s["task"], s["case"], s["status"]) for s in p["sessions"]] == [("handover", "fast", "pending")] * 2
    key, sid = p["access_key"], p["sessions"][0]["id"]
    participant = {"X-Participant-Key": key}
    assert httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=participant).status_code == 200
    for k in (1, 2, 3):  # under fast the cobot waits while the worker fastens
        r = httpx2.post(f"{base}/v1/sessions/{sid}/turns", json={"turn": k, "action": "fasten"}, headers=participant)
        assert r.status_code == 200
        time.sleep(r.json()["turn"]["robot_shown_after_s"])  # the next turn starts once the robot's answer shows
    page.click("#refresh")
    expect()(page.locator("#report tr")).to_have_count(1)  # Table 3 of the finished task session
    assert page.locator("#report tr td").all_inner_texts()[1:] == ["handover", "fasten fasten fasten", "fast: 30 s", "C1: 45 s"]
    page.select_option("#task", "")
    assert page.locator("#case option").all_inner_texts() == ["C2", "C1", "C3"]
    expect()(page.locator("#puzzle-fields")).to_be_visible()


@pytest.mark.slow
def test_the_page_clock_runs_from_the_servers_deadline_through_a_lock_and_a_reload_waits_for_the_robot(tmp_path, browser):
    """A database lock while the participant moves: the page's clock keeps counting down while
    the move is retried, and the move is recorded with the time the server first received it;
    a reload while the robot's answer shows (3 s) leaves the cubes disabled, the clock at no
    more than the turn limit once the turn starts."""
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "3")
    base = f"http://127.0.0.1:{port}"
    try:
        p = new_participant(base, case="C2", puzzles=["puzzle-2"], turn_limit_s=20)
        page = first_turn(browser, base, p)
        outside = sqlite3.connect(db, isolation_level=None)
        outside.execute("BEGIN IMMEDIATE")
        moved = time.time()
        place_with_keyboard(page, "orange", "A")
        expect()(page.locator("#connection")).to_be_visible(timeout=10_000)
        first = int(page.inner_text("#clock").split()[0])
        time.sleep(3.2)
        assert int(page.inner_text("#clock").split()[0]) <= first - 3  # the clock runs while the move is retried
        outside.execute("ROLLBACK")
        outside.close()
        expect()(page.locator("#connection")).to_be_hidden(timeout=10_000)
        with sqlite3.connect(db) as con:
            action, timed_out, acted_at = con.execute("SELECT human_action, timed_out, acted_at FROM turns").fetchone()
        assert (action, timed_out) == ("g", 0) and acted_at - moved < 1.5  # the time it was first received
        page.reload()  # during the robot's 3 s answer
        expect()(page.locator("#game")).to_be_visible(timeout=10_000)
        expect()(page.locator("#free .cube").first).to_be_disabled()
        expect()(page.locator("body")).to_have_attribute("data-phase", "human", timeout=10_000)
        assert int(page.inner_text("#clock").split()[0]) <= 20
        expect()(page.locator("#free .cube").first).to_be_enabled()
    finally:
        stop_server(proc)
