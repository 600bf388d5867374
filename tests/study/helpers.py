"""Shared helpers of the study tests: the shipped puzzles, Table 3's moves, a clock the test
moves by hand, a session of one puzzle started and a CSV of turns of a task of one's own."""

from __future__ import annotations

import numpy as np

from hrcopt.study import StudySettings, load_puzzles

PUZZLES = load_puzzles()
# puzzle-2: orange -> A, blue -> B. b, g, g of Table 3: blue in A (error), orange in A, blue in B.
TABLE3_MOVES = [("blue", "A"), ("orange", "A"), ("blue", "B")]


class Clock:
    def __init__(self, t: float = 1_000_000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def one_session(study, puzzle="puzzle-2", settings=StudySettings(robot_delay_s=1.0)):
    p = study.create_participant(settings, [puzzle])
    sid = p["sessions"][0]["id"]
    study.start(sid)
    return p, sid


def play_moves(study, sid, moves) -> None:
    """Play ``moves`` (cube, slot) in turn, the study's clock moved past each robot's answer
    (the server refuses a move while it shows)."""
    for cube, slot in moves:
        study.clock.t += study.play_turn(sid, cube, slot).turn["robot_shown_after_s"]


def pick_idle_drop_csv(path, participants: int) -> None:
    """A turns CSV of ``participants`` people, 12 turns each, of a task whose human actions are
    pick, idle and drop (drawn with P = 0.6, 0.3, 0.1; durations lognormal around 4.5 s)."""
    rows = ["participant,session,k,action,legal,duration_s"]
    rng = np.random.default_rng(0)
    for p in range(participants):
        for k in range(1, 13):
            a = ["pick", "idle", "drop"][int(rng.choice(3, p=[0.6, 0.3, 0.1]))]
            rows.append(f"P{p},S{p},{k},{a},pick|idle|drop,{rng.lognormal(1.5, 0.3):.3f}")
    path.write_text("\n".join(rows) + "\n")
