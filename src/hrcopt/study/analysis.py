"""The analysis of Sec. 5.3.3: each recorded session (the measured case, C2 in the paper) set
against the deduced other case (C1): the same human actions, the other robot's reactions
(Table 3), and per puzzle the mean and standard deviation of the task time, measured against
deduced (Figure 5).

The deduced run is the session's play (:mod:`hrcopt.study.plays`) under the other metric set,
fed the recorded human actions: on the puzzle :func:`hrcopt.tasks.assembly.replay` with the
session's durations and puzzle size, in any other task the task itself, turn by turn, with the
robot deciding as it did in the session. If the other robot would need more human actions than
were recorded (possible only when the deduced robot completes less, e.g. C2 deduced from a
measured C1), the sequence is continued with good actions, the paper's assumption ("if the human
does the good action once, they will continue to do it each time"), and the number of assumed
actions is reported. The same tables and Figure 5 follow for the sessions of any task.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from hrcopt.errors import InvalidGameError
from hrcopt.metrics import get_metric_set
from hrcopt.study.plays import PUZZLE_TASK
from hrcopt.study.storage import StudyStore
from hrcopt.tasks.assembly import REFERENCE_SET, STUDY_SET, PlayedIteration

def deduced_case(measured: str) -> str:
    """The comparison of the paper: a session measured under C2 (or any other metric set) is
    set against the state of the art, C1; one measured under C1 against C2."""
    return STUDY_SET if measured == REFERENCE_SET else REFERENCE_SET


@dataclass(frozen=True)
class CaseRun:
    """One column block of Table 3: the case, its iterations and the total time."""

    case: str
    iterations: tuple[PlayedIteration, ...]
    assumed_actions: int = 0

    @property
    def total_time_s(self) -> float:
        return float(sum(i.time for i in self.iterations))


@dataclass(frozen=True)
class SessionComparison:
    """Table 3 for one session: the measured run and the deduced run of the other case."""

    session_id: str
    participant_id: str
    puzzle_id: str
    kind: str
    cubes: int
    measured: CaseRun
    deduced: CaseRun
    wall_time_s: float
    replay_agrees: bool
    task: str = PUZZLE_TASK

    @property
    def human_actions(self) -> str:
        """The human's actions in order: ``bgg`` on the puzzle, a task's separated by spaces."""
        return ("" if self.task == PUZZLE_TASK else " ").join(i.human for i in self.measured.iterations)


def compare_session(session: Mapping, turns: Sequence[Mapping], other_case: str | None = None) -> SessionComparison:
    """Table 3 of one finished session (``session`` and ``turns`` are rows of the database):
    a puzzle's, or a task's (the same human actions played again in the task under the other
    metric set, through the session's own turn, :meth:`hrcopt.study.plays.TaskPlay.replay`)."""
    from hrcopt.study.session import Study

    if session["status"] != "finished":
        raise InvalidGameError(f"session {session['id']} is {session['status']}; only finished sessions can be compared")
    if not turns:
        raise InvalidGameError(f"session {session['id']} has no turns")
    measured_case = session["case_name"]
    play = Study.play_of(session)
    other = get_metric_set(other_case or deduced_case(measured_case), play.task).name
    measured = CaseRun(measured_case, tuple(PlayedIteration(t["human_action"], t["robot_action"], float(t["iteration_time_s"])) for t in turns))
    actions = [t["human_action"] for t in turns]
    agrees = play.replay(actions) == (list(measured.iterations), 0)
    try:
        deduced, assumed = play.under(other).replay(actions)
    except InvalidGameError as exc:
        raise InvalidGameError(f"session {session['id']}: {exc}") from None
    wall = float(sum(t["human_duration_s"] + t["robot_shown_after_s"] for t in turns))
    return SessionComparison(session["id"], session["participant_id"], session["puzzle_id"], session["kind"], play.size,
                             measured, CaseRun(other, tuple(deduced), assumed), wall, agrees, session["task"])


def compare_study(store: StudyStore, other_case: str | None = None, kinds: Iterable[str] = ("training", "study")) -> list[SessionComparison]:
    """Table 3 for every finished session of the given kinds, in recording order (``other_case``
    a registered metric set or, for a task's sessions, one of the task's own)."""
    kinds = tuple(kinds)
    out = []
    for s in store.sessions():
        if s["status"] == "finished" and s["kind"] in kinds:
            out.append(compare_session(s, store.turns(s["id"]), other_case))
    return out


@dataclass(frozen=True)
class PuzzleTimes:
    """One group of Figure 5: a puzzle's task times, measured and deduced (population std)."""

    puzzle_id: str
    sessions: int
    measured_case: str
    measured_mean_s: float
    measured_std_s: float
    deduced_case: str
    deduced_mean_s: float
    deduced_std_s: float


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    m = sum(values) / len(values)
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / len(values))


def puzzle_times(comparisons: Iterable[SessionComparison], kinds: Iterable[str] = ("study",)) -> list[PuzzleTimes]:
    """Figure 5: per puzzle (and measured/deduced case pair), the mean and the standard
    deviation (ddof=0) of the total task time over the sessions."""
    kinds = tuple(kinds)
    groups: dict[tuple[str, str, str], list[SessionComparison]] = {}
    for c in comparisons:
        if c.kind in kinds:
            groups.setdefault((c.puzzle_id, c.measured.case, c.deduced.case), []).append(c)
    out = []
    for (puzzle, mcase, dcase), items in sorted(groups.items()):
        mm, ms = _mean_std([c.measured.total_time_s for c in items])
        dm, ds = _mean_std([c.deduced.total_time_s for c in items])
        out.append(PuzzleTimes(puzzle, len(items), mcase, mm, ms, dcase, dm, ds))
    return out
