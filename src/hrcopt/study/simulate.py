"""A study with simulated participants: ``hrcopt study simulate``.

Each participant is drawn from a population (:class:`~hrcopt.humans.population.PopulationModel`:
their action probabilities theta ~ Dirichlet(alpha), alpha itself drawn from its posterior when
the population was fitted), then plays the protocol of Sec. 5.3.1 through the very session code
the web page uses (:class:`hrcopt.study.Study`: ``create_participant``, ``start``, ``play_turn``),
on a simulated clock, so that the database is indistinguishable from a real one:

* each turn the participant draws an action from theta restricted to what the board allows (on
  the last empty slot no error can be made: theta renormalised over g and w, the legal actions
  of :class:`~hrcopt.tasks.assembly.AssemblyTask` without ``last_slot_errors``, which ``study
  predict`` evaluates), and a concrete
  move for it (a free cube to its own slot for g, to a wrong empty slot for b, a pass for w);
  in a task fitted from its sessions (the population's ``task``: a scenario file's, registered
  by reading it), theta restricted to the human's legal actions in the task's state, and the
  action is the move;
* the move takes a duration drawn from the action's lognormal (1 s when the population has
  none); the clock advances by it, and the server records the turn as it would any other: a
  move arriving after the turn limit plus the grace is a timeout (a pass), one in the grace is
  recorded as lasting the limit; the next turn starts when the robot's answer shows.

``hrcopt study fit`` then recovers the population from the database.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.humans.population import LognormalDuration, PopulationModel
from hrcopt.metrics import get_metric_set
from hrcopt.study.decisions import PAPER_STUDY_DURATIONS, RobotSetting
from hrcopt.study.fit import legal_actions
from hrcopt.study.plays import PUZZLE_TASK, TaskSetting
from hrcopt.study.protocol import StudyProtocol
from hrcopt.study.puzzles import Puzzle, PuzzleBoard, load_puzzles
from hrcopt.study.session import Study, StudySettings
from hrcopt.study.storage import StudyStore
from hrcopt.tasks.assembly import HUMAN_ACTIONS, STUDY_SET, HumanModel

__all__ = ["SessionPlayer", "SimulatedClock", "SimulatedParticipant", "draw_turn", "play_session", "simulate_study"]

#: the simulated clock's start (2021-01-01, UTC): a fixed epoch, so that a run is reproducible
CLOCK_START = 1_609_459_200.0
#: how long a move takes when the population has no durations
DEFAULT_DURATION_S = 1.0
#: a session that has not finished after this many turns is abandoned (a human who only errs)
MAX_TURNS = 10_000


class SimulatedClock:
    """The session code's clock (``Study(clock=...)``), advanced by the simulation."""

    def __init__(self, start: float = CLOCK_START) -> None:
        self.now = float(start)

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += max(0.0, float(seconds))


@dataclass(frozen=True)
class SimulatedParticipant:
    """A simulated participant: the id the study gave them and the probabilities they drew."""

    id: str
    probabilities: dict[str, float]
    sessions: tuple[str, ...]


def _move(board: PuzzleBoard, action: str, rng: np.random.Generator) -> tuple[str | None, str | None]:
    """A concrete move for ``action`` on ``board`` (chosen with ``rng``)."""
    if action == "w":
        return None, None
    free = [board.puzzle.cube(c) for c in board.free_cubes]
    empty = board.empty_slots
    if action == "g":
        options = [(c.name, c.slot) for c in free if c.slot in empty]
    else:
        options = [(c.name, s) for c in free for s in empty if s != c.slot]
    cube, slot = options[int(rng.integers(len(options)))]
    return cube, slot


def draw_turn(legal: Sequence[str], board: PuzzleBoard | None, theta: Mapping[str, float],
              durations: Mapping[str, LognormalDuration], rng: np.random.Generator) -> tuple[str, tuple[str | None, str | None] | None, float]:
    """What the participant of probabilities ``theta`` does in a turn: an action drawn from
    theta restricted to the ``legal`` ones, on the puzzle's ``board`` a concrete move for it
    (cube, slot; a pass: None, None; no board: None), and how long it takes (drawn from the
    action's duration, :data:`DEFAULT_DURATION_S` without one)."""
    p = np.array([theta[a] for a in legal])
    if p.sum() <= 0:
        p = np.ones(len(legal))
    action = legal[int(rng.choice(len(legal), p=p / p.sum()))]
    move = None if board is None else _move(board, action, rng)  # drawn before the duration: one seed, one study, as before
    duration = float(durations[action].sample(rng)) if action in durations else DEFAULT_DURATION_S
    return action, move, duration


def _turn(study: Study, session_id: str, state: dict, theta: Mapping[str, float], durations: Mapping[str, LognormalDuration],
          clock: SimulatedClock, rng: np.random.Generator) -> dict:
    """One turn of the participant of probabilities ``theta`` in the session at ``state``."""
    if state.get("task_state") is not None:
        legal = tuple(a["name"] for a in state["task_state"]["actions"] if a["legal"])
        board = None
    else:
        board = PuzzleBoard.from_positions(study.puzzle_of(study.store.session(session_id)),
                                           [(p["slot"], p["cube"]) for p in state["board"]["positions"]])
        legal = legal_actions(board)
    action, move, duration = draw_turn(legal, board, theta, durations, rng)
    clock.advance(duration)
    if move is None:
        return study.play_turn(session_id, action=action).state
    return study.play_turn(session_id, *move).state


#: how a simulated participant's session is played: (study, session id, their probabilities,
#: their durations, the clock, the generator) -> None, the session finished
SessionPlayer = Callable[[Study, str, Mapping[str, float], Mapping[str, LognormalDuration], SimulatedClock, np.random.Generator], None]


def play_session(study: Study, session_id: str, theta: Mapping[str, float], durations: Mapping[str, LognormalDuration],
                 clock: SimulatedClock, rng: np.random.Generator) -> None:
    """Play a session through the session code, turn by turn (the web page's path): each turn
    starts when the robot's answer shows, the participant's move (:func:`draw_turn`) comes when
    its duration has passed."""
    state = study.start(session_id)
    for _turns in range(MAX_TURNS):
        if state["status"] == "finished":
            return
        clock.advance(state["turn_starts_in_s"] or 0.0)
        state = _turn(study, session_id, state, theta, durations, clock, rng)
    raise HrcoptError(f"the simulated participant did not finish session {session_id} in {MAX_TURNS} turns "
                      "(a population whose humans almost never place a cube?)")


def simulate_study(store: StudyStore, population: PopulationModel, participants: int, seed: int = 1, case: str | None = None,
                   turn_limit_s: float = 20.0, puzzles: dict[str, Puzzle] | None = None,
                   protocol: Sequence[str] | StudyProtocol | None = None, uncertainty: bool = True,
                   sessions: int | None = None, play: SessionPlayer = play_session) -> list[SimulatedParticipant]:
    """Add ``participants`` simulated participants drawn from ``population`` to the study of
    ``store`` (see the module docstring), each playing the protocol: a
    :class:`~hrcopt.study.protocol.StudyProtocol` (its puzzles under its conditions, the k-th
    participant of the study taking them in its counterbalanced order), puzzle ids played in
    order, or by default Sec. 5.3.1's two training puzzles and three drawn study puzzles (for
    the population of a task, ``sessions`` sessions of it, with the parameters its fitted
    sessions recorded), with the robot of metric set ``case`` (default C2; a protocol names its
    own; C3 plans on the population's mean; a task's robot models its human by the population's
    mean). ``uncertainty``: draw each participant's alpha from the population's posterior draws
    (else its predictive Dirichlet). Every draw comes from ``seed``. ``play`` plays each session
    (default :func:`play_session`, the web page's path; the simulated lab plays it in its scene,
    :class:`hrcopt.lab.session.LabSessions`)."""
    if isinstance(participants, bool) or not isinstance(participants, (int, np.integer)) or not 1 <= participants <= 100_000:
        raise HrcoptError(f"participants must be an integer in 1..100000, got {participants!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise HrcoptError(f"seed must be an integer >= 0, got {seed!r}")
    if isinstance(protocol, StudyProtocol):
        if case is not None:
            raise HrcoptError(f"the robot's case is the protocol's conditions ({', '.join(protocol.conditions)}); got also case {case!r}")
        conditions = protocol.conditions
    else:
        conditions = (STUDY_SET if case is None else case,)
    if population.task in (None, PUZZLE_TASK):
        if population.actions != HUMAN_ACTIONS:
            raise HrcoptError(f"the study's human plays g, w, b; the population is over {', '.join(population.actions)}")
        model = HumanModel.of(population.behaviour())
        needs = any(get_metric_set(c).quantities for c in conditions)  # C3 plans on the population's mean
        setting = RobotSetting(conditions[0], PAPER_STUDY_DURATIONS, model if needs else None)
    else:
        if isinstance(protocol, StudyProtocol):
            raise HrcoptError(f"a protocol file's puzzles are the puzzle study's; the population is of task {population.task!r}")
        setting = TaskSetting(population.task, conditions[0], population.study.get("task_parameters", {}),
                              {population.human: population.probabilities})
        population.for_agent(setting.play.human)
    settings = StudySettings(setting, turn_limit_s, None)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    latest = store.one("SELECT MAX(created_at) AS t FROM sessions")
    clock = SimulatedClock(max(CLOCK_START, (latest or {}).get("t") or 0.0) + 1.0)
    study = Study(store, puzzles if puzzles is not None else load_puzzles(), clock)
    earlier = store.query("SELECT COUNT(*) AS n FROM participants")[0]["n"]  # the counterbalancing goes on in a study added to
    durations = dict(population.durations)
    out = []
    for index in range(int(participants)):
        theta = population.sample_probabilities(rng, 1, uncertainty)[0]
        drawn = int(rng.integers(2**31))
        if isinstance(protocol, StudyProtocol):
            plan = protocol.plan(study.puzzles, earlier + index, drawn)
            person = study.create_participant(settings, [p for p, _ in plan], cases=[c for _, c in plan])
        else:
            person = study.create_participant(settings, protocol, drawn, sessions)
        played = [s["id"] for s in person["sessions"]]
        probabilities = dict(zip(population.actions, (float(x) for x in theta)))
        for sid in played:
            play(study, sid, probabilities, durations, clock, rng)
            clock.advance(60.0)  # between two puzzles
        out.append(SimulatedParticipant(person["id"], probabilities, tuple(played)))
    return out
