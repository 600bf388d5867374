"""The "bring your own task" tutorial (docs/bring_your_own_task.md) stays true: its example
files give the decisions and numbers the tutorial prints; those of the multi-turn handover
line (step 9) are checked against a Monte Carlo loop and a value iteration written out here by
hand, without the engine."""

from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hrcopt.scenario import load_scenario, parse_scenario

DOCS = Path(__file__).resolve().parents[2] / "docs"
EXAMPLE = DOCS / "examples" / "kitting.toml"
HANDOVER = DOCS / "examples" / "handover.toml"
TUTORIAL = DOCS / "bring_your_own_task.md"


def decisions(metrics: str) -> list[tuple[str, tuple[float, ...]]]:
    doc = tomllib.loads(EXAMPLE.read_text())
    doc["scenario"]["metrics"] = metrics
    return [(s.profile["arm"], tuple(round(u, 4) for u in s.utilities)) for _, s in parse_scenario(doc, "kitting").decisions()]


@pytest.mark.parametrize("metrics, expected", [
    ("plain", [("pick", (3.5, 1.4)), ("pick", (0.0, 1.4)), ("recover", (-3.5, 2.1))]),
    ("fast", [("idle", (3.5, 0.0)), ("pick", (0.0, 1.4)), ("recover", (-3.5, 2.1))]),
    ("fast_but_gentle", [("pick", (1.4, 0.28)), ("pick", (0.0, 1.4)), ("recover", (-1.4, 2.1))]),
    ("adaptive", [("pick", (3.5, 1.4)), ("pick", (0.0, 1.4)), ("recover", (-3.5, 2.1))]),
])
def test_tutorial_steps(metrics, expected):
    assert decisions(metrics) == expected


def test_tutorial_careful_operator_and_quantities():
    scenario = load_scenario(EXAMPLE)
    assert scenario.quantities("adaptive") == {"t_fast": 36.3333, "t_plain": 33.4545}
    careful = scenario.with_behaviour("operator", {"pick": 0.85, "idle": 0.1, "drop": 0.05})
    assert careful.quantities("adaptive") == {"t_fast": 15.5789, "t_plain": 22.3889}
    assert [s.profile["arm"] for _, s in careful.decisions()] == ["idle", "pick", "recover"]


def test_tutorial_swapped_weights_wait_again():
    doc = tomllib.loads(EXAMPLE.read_text())
    doc["scenario"]["metrics"] = "fast_but_gentle"
    swapped = copy.deepcopy(doc)
    terms = swapped["metric_sets"]["fast_but_gentle"]["terms"]
    terms[0]["weight"], terms[1]["weight"] = 0.6, 0.4
    assert parse_scenario(swapped, "k").decide({"operator": "pick"}).profile["arm"] == "idle"


def test_tutorial_mentions_what_it_shows():
    text = TUTORIAL.read_text()
    for needle in ("hrcopt run kitting.toml", "hrcopt export-efg kitting.toml", "t_plain = 33.4545", "pick -> idle",
                   "'time_to_completion': 74.0", "{'time': 105.0, 'iterations': 3}"):
        assert needle in text


# ---------------------------------------------------------------------------------------------
# Step 9: the handover line, written out by hand (the task's rules as the tutorial states them)

P = {"fasten": 0.6, "wait": 0.25, "drop": 0.15}   # the worker's behaviour
WORKER_TIME = {"fasten": 10.0, "wait": 0.0, "drop": 10.0}
COBOT_TIME = {"help": 25.0, "wait": 0.0, "hand_tool": 6.0, "fix": 15.0}
PARTS = 3
STATES = [(done, tool) for tool in (False, True) for done in range(PARTS)]  # (parts done, tool in hand)


def iteration(state, worker, cobot):
    """One iteration by hand: (its time, the worker's errors, the next state or None when the
    line is done). A fasten does two parts with the tool; the line is done at once when the
    worker fastens the last part; a dropped part is fixed at once (15 s)."""
    done, tool = state
    time = WORKER_TIME[worker]
    if worker == "fasten":
        done = min(done + (2 if tool else 1), PARTS)
        if done == PARTS:
            return time, 0, None
    if worker == "drop":
        return time + COBOT_TIME["fix"], 1, (done, tool)
    time += COBOT_TIME[cobot]
    if cobot == "help":
        done += 1
    if cobot == "hand_tool":
        tool = True
    return time, 0, (None if done == PARTS else (done, tool))


def plain(state, worker):  # R = 1: the cobot always helps (fixes after a drop)
    return "fix" if worker == "drop" else "help"


def fast(state, worker):  # Eq. 13: the slower cobot leaves a fasten to the worker
    return "fix" if worker == "drop" else ("wait" if worker == "fasten" else "help")


def cobot_choices(state, worker):
    return ["fix"] if worker == "drop" else ["help", "wait"] + ([] if state[1] else ["hand_tool"])


def by_hand_exact(policy, sweeps: int = 3000) -> tuple[float, float, float]:
    """Mean and std of the total time and the mean number of errors under ``policy``, by
    iterating m(s) = sum_a P(a) [c + m(s')] (and the second moment) to its fixed point."""
    m, q, e = ({s: 0.0 for s in STATES} for _ in range(3))
    for _ in range(sweeps):
        for s in STATES:
            mean = second = errors = 0.0
            for worker, p in P.items():
                c, err, nxt = iteration(s, worker, policy(s, worker))
                mn, qn, en = (0.0, 0.0, 0.0) if nxt is None else (m[nxt], q[nxt], e[nxt])
                mean += p * (c + mn)
                second += p * (c * c + 2 * c * mn + qn)
                errors += p * (err + en)
            m[s], q[s], e[s] = mean, second, errors
    start = (0, False)
    return m[start], float(np.sqrt(q[start] - m[start] ** 2)), e[start]


def by_hand_optimum(sweeps: int = 3000) -> tuple[dict, dict]:
    """Value iteration (Eq. 8 with the time as cost): V(s) = sum_a P(a) min_r [c + V(s')], and
    the value of every choice."""
    value = {s: 0.0 for s in STATES}

    def q(s, worker, cobot):
        c, _, nxt = iteration(s, worker, cobot)
        return c + (0.0 if nxt is None else value[nxt])

    for _ in range(sweeps):
        for s in STATES:
            value[s] = sum(p * min(q(s, w, r) for r in cobot_choices(s, w)) for w, p in P.items())
    return value, {(s, w, r): q(s, w, r) for s in STATES for w in P for r in cobot_choices(s, w)}


def by_hand_monte_carlo(policies, games: int, seed: int) -> list[dict]:
    """The paired games of Sec. 5.4.4 by hand: game k's j-th worker action inverts the j-th
    uniform number of game k (drawn 64 columns at a time for all games), the same for every
    cobot. Per cobot: the total time of every game, the errors and the worker's actions."""
    rng = np.random.Generator(np.random.PCG64(seed))
    chunks: list[np.ndarray] = []

    def uniform(k: int, j: int) -> float:
        while len(chunks) * 64 <= j:
            chunks.append(rng.random((games, 64)))
        return float(chunks[j // 64][k, j % 64])

    out = []
    for policy in policies:
        times, errors, actions = np.zeros(games), np.zeros(games), np.zeros(games)
        for k in range(games):
            state, j = (0, False), 0
            while state is not None:
                u, total = uniform(k, j), 0.0
                j += 1
                worker = "drop"
                for name, p in P.items():
                    total += p
                    if u < total:
                        worker = name
                        break
                c, err, state = iteration(state, worker, policy(state, worker))
                times[k] += c
                errors[k] += err
                actions[k] += 1
        out.append({"time": times, "errors": errors, "actions": actions})
    return out


def doc_line(pattern: str) -> re.Match:
    found = re.search(pattern, TUTORIAL.read_text())
    assert found, pattern
    return found


def test_the_tutorials_handover_file_is_the_example_file():
    block = TUTORIAL.read_text().split("<!-- doc-test\nwrite handover.toml\n-->\n```toml\n", 1)[1].split("```", 1)[0]
    assert block == HANDOVER.read_text()


def test_handover_exact_numbers_are_those_of_a_loop_by_hand():
    plain_by_hand, fast_by_hand = by_hand_exact(plain), by_hand_exact(fast)
    line = load_scenario(HANDOVER)
    engine = line.evaluate(["plain", "fast"])
    for name, (mean, std, errors) in (("plain", plain_by_hand), ("fast", fast_by_hand)):
        assert engine[name].mean == pytest.approx(mean, abs=1e-9)
        assert engine[name].std == pytest.approx(std, abs=1e-9)
        assert engine[name].measures["number_of_human_errors"] == pytest.approx(errors, abs=1e-9)
        # the tutorial's `hrcopt simulate --exact` and `hrcopt optimize` lines
        doc_line(rf"  {name} +mean time {mean:.2f} s \(std {std:.2f}\), human errors {errors:.4f}, error ratio ")
        doc_line(rf"  {name} +expected time {mean:.3f} s \(std {std:.3f}\), expected human errors {errors:.4f}")
        doc_line(rf"{name}: {mean:.3f} s, std {std:.3f}, {errors:.4f} errors")
    improvement = (plain_by_hand[0] - fast_by_hand[0]) / plain_by_hand[0] * 100
    # the two robots' lines and the two decisions a tie decided (step 11), then Eq. 16
    doc_line(rf"handover \(handover.toml\): 3 units, exact\n(.*\n){{4}}  fast against plain: time improvement {improvement:.2f} % ")


def test_handover_optimum_is_a_value_iteration_by_hand():
    value, q = by_hand_optimum()
    best = load_scenario(HANDOVER).optimal()
    assert best.expected_cost == pytest.approx(value[(0, False)], abs=1e-9)
    # every choice of the engine's optimal cobot is optimal by hand (ties have equal values)
    table = best.table
    for n in table.decisions:
        turn = table.turns[n]
        s = (turn.start.done, turn.start.flag("tool_ready"))
        chosen = table.legal[n][best.policy[n]]
        worker = turn.actions[0]
        assert q[(s, worker, chosen)] <= min(q[(s, worker, r)] for r in cobot_choices(s, worker)) + 1e-9
    assert engine_choice(best, (0, False), "fasten") == "hand_tool"
    doc_line(r"  done 0: worker fasten -> hand_tool / ")
    mean, std, errors = by_hand_exact(lambda s, w: engine_choice(best, s, w))
    assert mean == pytest.approx(value[(0, False)], abs=1e-9)
    doc_line(rf"  optimal +expected time {mean:.3f} s \(std {std:.3f}\), expected human errors {errors:.4f}")


def engine_choice(best, s, worker) -> str:
    """The optimal cobot's choice after the worker's action in state s (any, where the worker's
    action ends the line and the cobot does not act)."""
    state = best.table.task.state(s[0], ["tool_ready"] if s[1] else [])
    n = best.table.node(state, (worker,))
    return best.table.legal[n][best.policy[n]] if best.table.legal[n] else "wait"


def test_handover_monte_carlo_is_the_paired_loop_by_hand():
    """The tutorial's 10,000 paired games (seed 1), replayed by the loop above: the same games,
    so the same printed numbers; and within sampling error of the exact means by hand."""
    games = 10_000
    fast_games, plain_games = by_hand_monte_carlo([fast, plain], games, 1)
    z = 1.959964  # mean +/- z standard errors: the 95 % interval

    def figure(x, digits, unit=""):
        se = x.std(ddof=1) / np.sqrt(games)
        return (rf"{x.mean():.{digits}f}{unit} \(se {se:.{digits}f}, 95 % \[{x.mean() - z * se:.{digits}f}, "
                rf"{x.mean() + z * se:.{digits}f}\]")

    for name, played, exact in (("fast", fast_games, by_hand_exact(fast)), ("plain", plain_games, by_hand_exact(plain))):
        t = played["time"]
        ratio = played["errors"] / played["actions"]
        doc_line(rf"  {name} +mean time {figure(t, 2, ' s')}; std {t.std():.2f}, min {t.min():g}, max {t.max():g}\)\n"
                 rf" +human errors {figure(played['errors'], 4)}\), error ratio {figure(ratio, 4)}\)")
        assert abs(t.mean() - exact[0]) <= 4 * exact[1] / np.sqrt(games)
    x, y = fast_games["time"], plain_games["time"]
    improvement = (y.mean() - x.mean()) / y.mean() * 100
    se = 100 * (x / y.mean() - x.mean() * y / y.mean() ** 2).std(ddof=1) / np.sqrt(games)  # Eq. 16 by the delta method
    reduction = (0.15 - float(np.mean(fast_games["errors"] / fast_games["actions"]))) / 0.15 * 100
    change = fast_games["errors"].mean() - plain_games["errors"].mean()
    doc_line(rf"  fast against plain: time improvement {improvement:.2f} % \(se {se:.2f}, 95 % \[{improvement - z * se:.2f}, "
             rf"{improvement + z * se:.2f}\]\) \(Eq. 16\)\n"
             rf"  fast: Eq. 17 ratio to I3 {reduction:.2f} % \(se [^\n]*; human errors per task, fast - plain: \+{change:.4f} "
             rf"\(se [^\n]*\]\), \+{change / plain_games['errors'].mean() * 100:.2f} % \(se ")


def test_handover_the_tool_and_the_replayed_game():
    """Step 9's Python block: a worker who never errs is done in 26 s with the best cobot."""
    time, state = 0.0, (0, False)
    value, q = by_hand_optimum()
    c, _, state = iteration(state, "fasten", "hand_tool")  # the optimal choice (checked above)
    assert q[((0, False), "fasten", "hand_tool")] == pytest.approx(min(q[((0, False), "fasten", r)] for r in
                                                                       cobot_choices((0, False), "fasten")))
    time += c
    c, _, state = iteration(state, "fasten", "wait")  # two parts at once with the tool: done
    time += c
    assert state is None and time == 26.0
    doc_line(r"\[\('fasten', 'hand_tool'\), \('fasten',\)\] 26\.0")


# ---------------------------------------------------------------------------------------------
# Ties: after a fasten the fast cobot's wait and hand_tool are both worth U = 0 (G = 0, Eq. 12)

def fast_handing_tool(state, worker):  # the fast cobot whose ties go to hand_tool
    if worker == "fasten":
        return "wait" if state[1] else "hand_tool"
    return fast(state, worker)


def with_line(text: str, rule: str | None = None):
    from hrcopt.scenario import parse_scenario

    if rule is not None:
        text = text.replace('observe = ["worker"]', f'observe = ["worker"]\ntie_break = {rule}')
    return parse_scenario(tomllib.loads(text), "handover.toml")


WAIT = '  { name = "wait", duration = 0, progress = 0, description = "wait" },\n'
TOOL = '  { name = "hand_tool", duration = 6, progress = 0, description = "hand the worker the power tool" },\n'


def test_a_tie_is_decided_by_the_declared_rule_not_silently_by_the_order():
    """Listing hand_tool before wait changed the fast cobot's exact time under the order rule
    (its only one before): 56.47 s -> 52.57 s, both a loop by hand. A declared rule decides the
    same whatever the order; the default, "first", keeps the shipped file's numbers."""
    text = HANDOVER.read_text()
    assert WAIT + TOOL in text
    swapped = text.replace(WAIT + TOOL, TOOL + WAIT)
    waiting, handing = by_hand_exact(fast)[0], by_hand_exact(fast_handing_tool)[0]
    assert (round(waiting, 2), round(handing, 2)) == (56.47, 52.57)
    assert with_line(text).evaluate(["fast"])["fast"].mean == pytest.approx(waiting, abs=1e-9)
    assert with_line(swapped).evaluate(["fast"])["fast"].mean == pytest.approx(handing, abs=1e-9)
    for rule, expected in (('"prefer-wait"', waiting), ('["hand_tool", "wait"]', handing)):
        for document in (text, swapped):
            mean = with_line(document, rule).evaluate(["fast"])["fast"].mean
            assert mean == pytest.approx(expected, abs=1e-9), (rule, document is text)
    random = [with_line(d, '"random"').evaluate(["fast"])["fast"].mean for d in (text, swapped)]
    assert random[0] == random[1] and min(abs(random[0] - waiting), abs(random[0] - handing)) < 1e-9


def test_an_illegal_action_at_a_tie_gives_way_to_the_legal_one():
    """d_{M,S} decides over the legal actions: with the cobot's wait legal only once the tool
    is handed, the tie at U = 0 after a fasten (wait illegal, hand_tool legal) takes hand_tool;
    before, the tree took the first listed (wait) and the robot was refused."""
    text = HANDOVER.read_text().replace(
        'wait = [{ left = "flag(misaligned)", op = "==", right = 0 }]',
        'wait = [{ left = "flag(misaligned)", op = "==", right = 0 }, { left = "flag(tool_ready)", op = "==", right = 1 }]')
    line = with_line(text)
    start = line.task.initial_state()
    decision = line.robot("fast").decision_after(start, {"worker": "fasten"})
    assert decision.action == "hand_tool" and decision.utilities["wait"] == decision.utilities["hand_tool"] == 0.0
    assert decision.alternatives == ("hand_tool",)  # the only legal action at the top: no tie among legal ones
    assert line.evaluate(["fast"])["fast"].mean == pytest.approx(by_hand_exact(fast_handing_tool)[0], abs=1e-9)


def test_tie_break_is_read_from_the_file_and_refused_when_wrong():
    from hrcopt.errors import ScenarioError

    text = HANDOVER.read_text()
    assert with_line(text).tie_break.label == "first"
    assert with_line(text, '["wait", "help"]').decision_function().tie_break.rule == ("wait", "help")
    for rule, mentions in (('"last"', "scenario.tie_break: expected one of first, prefer-wait, random, got 'last'"),
                           ('["nap"]', "scenario.tie_break[0]: expected an action of an agent"),
                           ('"first"\ntie_seed = 3', "scenario.tie_seed: expected tie_break = \"random\"")):
        with pytest.raises(ScenarioError, match=re.escape(mentions)):
            with_line(text, rule)
