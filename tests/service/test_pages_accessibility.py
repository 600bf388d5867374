"""The participant and experimenter pages for a participant who reads them and for assistive
technology, in a real headless Chromium (Debian's /usr/bin/chromium through Playwright)
against a real ``hrcopt serve``: axe-core (the copy bundled in the axe-playwright-python
package, injected into the page, nothing fetched) finds no violation on any screen of either
page; the puzzle page states the goal and what "Task time" counts; the history says each turn
once; a busy database is a plain sentence; the time running low is said aloud (an assertive
live region, and speech where the browser has it); the experimenter page has its h1."""

from __future__ import annotations

import re

import pytest

from tests.service.test_pages import CHROMIUM, browser, expect, first_turn, new_participant, place_with_keyboard, server  # noqa: F401

pytest.importorskip("axe_playwright_python")
pytestmark = [pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed at /usr/bin/chromium "
                                                               "(apt-get install chromium; .ci/run installs it)"),
              pytest.mark.slow]  # a server and a browser each: 15-30 s a test


def violations(page) -> list[str]:
    """axe-core's violations on the page as it is now (WCAG 2.1 A and AA and best practices)."""
    from axe_playwright_python.sync_playwright import Axe

    results = Axe().run(page)
    return [f"{v['id']}: {v['help']} ({', '.join(n['target'][0] for n in v['nodes'])})"
            for v in results.response["violations"]]


def test_the_participant_page_has_no_axe_violation_on_any_screen(server, browser):  # noqa: F811
    base, _, _, _ = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"])
    page = browser.new_page()
    page.goto(f"{base}/")
    expect()(page.locator("#key")).to_be_focused()
    assert violations(page) == []                                          # the access code
    page.fill("#key", p["access_key"])
    page.keyboard.press("Enter")
    expect()(page.locator("#overview")).to_be_visible()
    assert violations(page) == []                                          # the puzzles
    page.click("#start")
    expect()(page.locator("body")).to_have_attribute("data-phase", "human", timeout=10_000)
    assert violations(page) == []                                          # a turn
    place_with_keyboard(page, "blue", "A")
    expect()(page.locator("body")).to_have_attribute("data-phase", "human", timeout=10_000)
    assert violations(page) == []                                          # a turn with its history
    place_with_keyboard(page, "orange", "A")
    place_with_keyboard(page, "blue", "B")
    expect()(page.locator("#done")).to_be_visible(timeout=10_000)
    assert violations(page) == []                                          # the puzzle done


def test_the_experimenter_page_has_no_axe_violation_and_its_h1(server, browser):  # noqa: F811
    from tests.service.conftest import TOKEN

    base, _, _, _ = server
    new_participant(base, puzzles=["puzzle-2"])
    page = browser.new_page()
    page.goto(f"{base}/experimenter")
    assert violations(page) == []
    page.goto(f"{base}/experimenter#token={TOKEN}")
    page.reload()
    expect()(page.locator("#auth-state")).to_have_text("token accepted")
    assert violations(page) == []
    assert page.locator("h1:visible").count() == 1


def test_the_puzzle_page_states_the_goal_and_what_task_time_counts(server, browser):  # noqa: F811
    base, _, _, _ = server
    p = new_participant(base, case="C1", puzzles=["puzzle-2"])  # orange -> A, blue -> B
    page = first_turn(browser, base, p)
    goal = page.inner_text("#goal")
    assert "Each cube has one right slot" in goal and "The robot knows where every cube goes" in goal
    help_id = page.locator("#task-time").evaluate("e => e.parentElement.getAttribute('aria-describedby')")
    explained = page.inner_text(f"#{help_id}")
    assert "Task time is the time the study counts, not the clock" in explained and "robot" in explained
    # C1: the human's right cube, then the robot's: the puzzle is done in one turn
    place_with_keyboard(page, "orange", "A")
    expect()(page.locator("#done")).to_be_visible(timeout=10_000)
    assert page.inner_text("#done p") == "Task time: 80 s in 1 turn."  # Table 3: 20 s of the human's + 60 s of the robot's


def test_the_history_says_a_pass_once(server, browser):  # noqa: F811
    base, _, _, _ = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"])
    page = first_turn(browser, base, p)
    page.click("#pass")  # C2: the robot answers a pass with its own move
    expect()(page.locator("#history li")).to_have_count(1, timeout=10_000)
    line = page.inner_text("#history li")
    assert line.startswith("Turn 1: You passed, so the robot put the ") and line.count("passed") == 1, line


LOCK_HOLDER = """
import sqlite3, sys
con = sqlite3.connect(sys.argv[1], isolation_level=None)
con.execute("BEGIN EXCLUSIVE")
print("locked", flush=True)
sys.stdin.readline()
con.execute("ROLLBACK")
"""


def test_a_busy_database_is_a_plain_sentence_on_the_page(server, browser):  # noqa: F811
    import subprocess
    import sys

    base, db, _, _ = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"])
    page = first_turn(browser, base, p)
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(db)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        page.click("#pass")
        expect()(page.locator("#connection")).to_be_visible(timeout=10_000)
        banner = page.inner_text("#connection")
        assert banner == "The study is busy for a moment, retrying…", banner
        assert violations(page) == []
    finally:
        holder.communicate("\n", timeout=30)
    expect()(page.locator("#connection")).to_be_hidden(timeout=20_000)
    expect()(page.locator("#history li")).to_have_count(1, timeout=20_000)  # the pass, recorded once the lock went


SPEECH = """
window.__spoken = [];
if ("speechSynthesis" in window) {
  window.speechSynthesis.speak = (u) => window.__spoken.push(u.text);
}
"""


def test_the_time_running_low_is_said_aloud(server, browser):  # noqa: F811
    base, _, _, _ = server
    p = new_participant(base, case="C2", puzzles=["puzzle-2"], turn_limit_s=8)
    page = first_turn(browser, base, p, init_script=SPEECH)  # what the page asks the browser to say
    warning = page.locator("#clock-warning")
    assert warning.get_attribute("aria-live") == "assertive" and warning.inner_text() == ""
    expect()(warning).to_have_text(re.compile(r"^[1-5] seconds left in your turn\.$"), timeout=10_000)
    assert int(page.inner_text("#clock").split()[0]) <= 5
    if page.evaluate("'speechSynthesis' in window"):
        assert page.evaluate("window.__spoken") == [warning.inner_text()]  # said once
