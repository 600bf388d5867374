"""End to end in a real headless Chromium (Debian's /usr/bin/chromium through Playwright): a
participant plays a whole puzzle on the participant page, including an error the robot
corrects; then the rows in the database and the report's totals (Table 3) are checked. Also: a
turn left to the clock becomes a pass, and the experimenter page creates a participant."""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

CHROMIUM = Path("/usr/bin/chromium")
TOKEN = "browser-test-token"
ADMIN = {"Authorization": f"Bearer {TOKEN}"}
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed at /usr/bin/chromium "
                                                              "(apt-get install chromium; .ci/run installs it)")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server(tmp_path):
    db, port = tmp_path / "study.sqlite", free_port()
    proc = subprocess.Popen([sys.executable, "-m", "hrcopt.cli.main", "serve", "--port", str(port), "--db", str(db),
                             "--token", TOKEN, "--robot-delay", "0.5"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while True:
        if proc.poll() is not None:
            raise AssertionError(proc.stderr.read().decode())
        try:
            if httpx.get(f"{base}/healthz", timeout=0.5).status_code == 200:
                break
        except httpx.HTTPError:
            if time.monotonic() > deadline:
                proc.kill()
                raise
            time.sleep(0.1)
    yield base, db
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        yield b
        b.close()


def new_participant(base: str, **body) -> dict:
    r = httpx.post(f"{base}/v1/admin/participants", json=body, headers=ADMIN)
    assert r.status_code == 201, r.text
    return r.json()


def wait_human_turn(page) -> None:
    page.wait_for_selector("body[data-phase='human']", timeout=10_000)


def place(page, cube: str, slot: str) -> None:
    wait_human_turn(page)
    page.click(f"#free [data-cube='{cube}']")
    page.click(f"#board [data-slot='{slot}']")


def test_a_participant_plays_a_whole_puzzle_in_chromium(server, browser, tmp_path):
    base, db = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"])  # orange -> A, blue -> B
    page = browser.new_page()
    page.goto(f"{base}/#key={p['access_key']}")
    page.wait_for_selector("#overview:not(.hidden)")
    assert "puzzle-2" in page.inner_text("#protocol")
    page.click("#start")
    page.wait_for_selector("#game:not(.hidden)")
    assert page.inner_text("#puzzle-name") == "Puzzle two (2 cubes)"
    assert page.locator("#board .slot").count() == 2 and page.locator("#free .cube").count() == 2

    place(page, "blue", "A")  # an error: the robot corrects it
    page.wait_for_function("document.getElementById('robot-says').textContent.includes('Take the blue cube off slot A.')")
    wait_human_turn(page)
    assert page.locator("#board .slot.filled").count() == 0 and page.locator("#free .cube").count() == 2
    assert page.inner_text("#task-time") == "80"
    clock = int(page.inner_text("#clock").split()[0])
    assert 15 <= clock <= 20

    place(page, "orange", "A")  # good: the robot (C2) passes
    page.wait_for_function("document.getElementById('robot-says').textContent.includes('I pass my turn.')")
    wait_human_turn(page)
    assert page.locator("#board [data-slot='A'] [data-cube='orange']").count() == 1
    assert page.inner_text("#task-time") == "120"

    place(page, "blue", "B")  # completes the puzzle
    page.wait_for_selector("#done:not(.hidden)")
    assert page.inner_text("#done-time") == "140" and page.inner_text("#done-turns") == "3"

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
    header, row = sessions[0].split(","), sessions[1].split(",")
    totals = dict(zip(header, row))
    assert (totals["human_actions"], totals["measured_total_s"], totals["deduced_total_s"]) == ("bgg", "140.0", "160.0")
    assert (out / "figure5.png").stat().st_size > 1000


def test_a_turn_left_to_the_clock_is_a_pass_and_the_page_resumes_after_a_reload(server, browser):
    base, db = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"], turn_limit_s=2)
    page = browser.new_page()
    page.goto(f"{base}/#key={p['access_key']}")
    page.click("#start")
    # nobody plays: after 2 s the turn passes and the robot (after w: good) places a cube
    page.wait_for_function("document.getElementById('robot-says').textContent.includes('Put the orange cube in slot A.')",
                           timeout=10_000)
    wait_human_turn(page)
    page.reload()  # the session resumes where it was
    page.wait_for_selector("#game:not(.hidden)")
    wait_human_turn(page)
    assert page.locator("#board [data-slot='A'] [data-cube='orange']").count() == 1
    place(page, "blue", "B")
    page.wait_for_selector("#done:not(.hidden)")
    con = sqlite3.connect(db)
    rows = con.execute("SELECT human_action, timed_out, human_duration_s, robot_action FROM turns ORDER BY k").fetchall()
    resumes = con.execute("SELECT resumes FROM sessions").fetchone()[0]
    con.close()
    assert rows[0] == ("w", 1, 2.0, "g") and rows[1][:2] == ("g", 0)
    assert resumes == 1


def test_the_experimenter_page_needs_the_token_and_creates_a_participant(server, browser):
    base, _ = server
    page = browser.new_page()
    page.goto(f"{base}/experimenter")
    page.fill("#token", "wrong")
    page.click("#token-go")
    page.wait_for_function("document.getElementById('auth-state').textContent.includes('experimenter token')")
    page.goto(f"{base}/experimenter#token={TOKEN}")
    page.reload()
    page.wait_for_function("document.getElementById('auth-state').textContent === 'token accepted'")
    page.select_option("#case", "C3")
    page.fill("#i1", "0.6")
    page.fill("#i2", "0.2")
    page.click("#create")
    page.wait_for_function("document.getElementById('created').textContent.includes('Participant P-')")
    page.wait_for_function("document.querySelectorAll('#sessions tr').length === 5")
    text = page.inner_text("#sessions")
    assert "training-1" in text and "C3 (0.6, 0.2)" in text
    listed = httpx.get(f"{base}/v1/admin/participants", headers=ADMIN).json()
    assert len(listed) == 1 and [s["kind"] for s in listed[0]["sessions"]] == ["training"] * 2 + ["study"] * 3
