"""The real experiment's protocol and turns (Sec. 5.3.1), for the web service and the terminal.

* A participant (a pseudonymous id, never a name) gets a protocol: the two training puzzles,
  then three puzzles drawn at random from the five study puzzles (or an explicit list).
* A session is one puzzle. Each turn the human moves (or passes; a turn not played within the
  turn limit, 20 s in the protocol, is recorded as a pass ``w``), the robot decides by
  d_{M,S} on the case's utilities (:mod:`hrcopt.study.decisions`), and its answer is made
  concrete on the board. The turn is committed before the answer is returned: a crash loses
  nothing that was acknowledged, and a session resumes from the database.
* Times: each turn records the human's measured duration and the accounted iteration time
  (t_h of the human action + t_r of the reaction, as in Table 3).
* The turn's deadline is the server's: it is stored, and neither a reload of the page nor a
  restart of the server moves it.
* Blinding: the participant never learns the experimental condition (the robot's case, the
  human model I1/I2) nor the robot's utilities; :func:`participant_view` removes them from
  everything a participant is shown (:data:`EXPERIMENTER_ONLY`).
"""

from __future__ import annotations

import json
import re
import secrets
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from hrcopt.core.memo import BoundedCache
from hrcopt.errors import HrcoptError, InvalidDurationError, UnknownNameError
from hrcopt.study.decisions import RobotSetting
from hrcopt.study.plays import PUZZLE_TASK, PuzzlePlay, TaskPlay, TaskSetting
from hrcopt.study.protocol import PAPER_PROTOCOL
from hrcopt.study.puzzles import Puzzle
from hrcopt.study.storage import TURN_COLUMNS, StudyStore, dumps

TURN_LIMIT_S = 20.0
#: slack for the network between the page's clock and the server's
CLOCK_GRACE_S = 2.0
_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
#: what only the experimenter sees: the condition (case, I1, I2) and the robot's reasoning
EXPERIMENTER_ONLY = frozenset({"case", "i1", "i2", "utilities", "t_C1", "t_C2"})


#: how many puzzle definitions :meth:`Study.puzzle_of` keeps read
PUZZLE_CACHE = 256
_PUZZLES = BoundedCache(PUZZLE_CACHE)
#: the sessions of a task in a participant's protocol, unless the experimenter says otherwise
TASK_SESSIONS = 3
#: the plays of task sessions, by everything they are made from (the task's factory too: a
#: task registered again under its name is another key)
_TASK_PLAYS = BoundedCache(256)


class SessionNotFoundError(HrcoptError):
    """No such participant or session (or not this participant's)."""


class SessionStateError(HrcoptError):
    """The session is not in a state that allows the request (not started, finished...)."""


@dataclass(frozen=True)
class StudySettings:
    """A participant's setting: the robot's case and durations (the puzzle's
    :class:`RobotSetting`), or the task, its metric set and model of the humans
    (:class:`~hrcopt.study.plays.TaskSetting`); the turn limit, and how long the robot's answer
    takes to appear (``robot_delay_s``; None: the accounted robot time, as a real robot; the
    paper's demo: account 60 s, show after 1 s)."""

    robot: RobotSetting | TaskSetting = RobotSetting()
    turn_limit_s: float = TURN_LIMIT_S
    robot_delay_s: float | None = 1.0

    def __post_init__(self) -> None:
        for name in ("turn_limit_s", "robot_delay_s"):
            value = getattr(self, name)
            if value is None and name == "robot_delay_s":
                continue
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise InvalidDurationError(f"{name} must be a number of seconds, got {value!r}") from None
            if not (0 <= v <= 3600) or (name == "turn_limit_s" and v <= 0):
                raise InvalidDurationError(f"{name} must be in {'(0' if name == 'turn_limit_s' else '[0'}, 3600] s, got {value!r}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class TurnResult:
    """What the participant is told after a move: the recorded turn and the new state."""

    turn: dict
    state: dict
    #: the turn had been recorded already: this is the same answer again (a retried request)
    replayed: bool = False


def new_id(prefix: str, nbytes: int = 4) -> str:
    return f"{prefix}{secrets.token_hex(nbytes).upper()}"


class Study:
    """The protocol and the turns of a study stored in a :class:`StudyStore`."""

    def __init__(self, store: StudyStore, puzzles: Mapping[str, Puzzle], clock: Callable[[], float] = time.time) -> None:
        self.store = store
        self.puzzles = dict(puzzles)
        self.clock = clock
        if store.read_only:
            return  # an archived study: read, export, report
        # Only the puzzles not stored as they are now are written: a server process that starts
        # on a study it served before (a worker replaced by ``hrcopt serve --workers``) never
        # waits for the write lock, which another program may hold.
        stored = {r["id"]: tuple(r.values()) for r in store.query("SELECT id, name, kind, size, definition FROM puzzles")}
        changed = [row for row in ((p.id, p.name, p.kind, p.size, dumps(p.as_dict())) for p in self.puzzles.values())
                   if stored.get(row[0]) != row]
        if not changed:
            return
        with store.transaction() as db:
            for row in changed:
                db.execute("INSERT INTO puzzles VALUES (?, ?, ?, ?, ?) ON CONFLICT(id) DO UPDATE SET name=excluded.name, "
                           "kind=excluded.kind, size=excluded.size, definition=excluded.definition", row)

    # -- protocol ---------------------------------------------------------------------------
    def protocol(self, puzzles: Sequence[str] | None = None, seed: int | None = None) -> list[str]:
        """The puzzle ids of a protocol: ``puzzles`` as given, or Sec. 5.3.1's: the two training
        puzzles, then three drawn at random (``seed``) from the five study puzzles
        (:data:`~hrcopt.study.protocol.PAPER_PROTOCOL`)."""
        if puzzles is None:
            return PAPER_PROTOCOL.draw(self.puzzles, seed)
        chosen = list(puzzles)
        if not chosen:
            raise UnknownNameError("a protocol needs at least one puzzle")
        for p in chosen:
            if p not in self.puzzles:
                raise UnknownNameError(f"unknown puzzle {p!r}; expected one of {', '.join(sorted(self.puzzles))}")
        return chosen

    def create_participant(self, settings: StudySettings, puzzles: Sequence[str] | None = None, seed: int | None = None,
                           sessions: int | None = None, cases: Sequence[str] | None = None) -> dict:
        """A new pseudonymous participant with their protocol (one pending session per puzzle,
        or ``sessions`` sessions of the task of a :class:`TaskSetting`, :data:`TASK_SESSIONS` by
        default). ``cases``: on the puzzles, each session's robot case (a within-subject
        protocol's conditions, :meth:`hrcopt.study.protocol.StudyProtocol.plan`), one per
        puzzle; default the setting's for all."""
        r = settings.robot
        if isinstance(r, TaskSetting):
            play = r.play
            count = TASK_SESSIONS if sessions is None else sessions
            if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 100:
                raise UnknownNameError(f"a task's protocol has 1 to 100 sessions, got {count!r}")
            definition = play.definition()
            start = dumps(play.record(play.task.initial_state())["state"])
            durations = [a.duration for a in play.human.actions], [a.duration for a in play.robot.actions]
            if cases is not None:
                raise UnknownNameError("a task's sessions are played under the task setting's metric set; cases are the puzzles'")
            plays, robots = [(play.name, "study", definition)] * count, [r.case] * count
            task, parameters, humans, i1, i2 = play.name, dumps(dict(r.parameters)), dumps(play.humans_document), None, None
        else:
            chosen = self.protocol(puzzles, seed)
            if cases is not None and len(cases) != len(chosen):
                raise UnknownNameError(f"a protocol gives each of its {len(chosen)} puzzles a case, got {len(cases)} cases")
            robots = [r.case] * len(chosen) if cases is None else [RobotSetting(c, r.durations, r.model).case for c in cases]
            plays = [(p, self.puzzles[p].kind, self.puzzles[p].as_dict()) for p in chosen]
            start = dumps({"placed": 0, "wrong": False})
            durations = list(r.durations.human), list(r.durations.robot)
            m = r.model
            i1, i2 = (None, None) if m is None else (m.i1, m.i2)
            task, parameters = PUZZLE_TASK, "{}"
            humans = None if m is None else dumps({"human": {"g": i1, "w": i2, "b": 1 - i1 - i2}})
        now = self.clock()
        pid, key = new_id("P-"), secrets.token_urlsafe(12)
        with self.store.transaction() as db:
            if isinstance(r, TaskSetting):
                db.execute("INSERT INTO puzzles VALUES (?, ?, ?, ?, ?) ON CONFLICT(id) DO UPDATE SET name=excluded.name, "
                           "kind=excluded.kind, size=excluded.size, definition=excluded.definition",
                           (play.name, play.description, "study", play.units, dumps(definition)))
            db.execute("INSERT INTO participants VALUES (?, ?, ?)", (pid, key, now))
            for position, (played, kind, definition_) in enumerate(plays, start=1):
                db.execute(
                    "INSERT INTO sessions (id, participant_id, position, kind, puzzle_id, puzzle, case_name, i1, i2, human_times, "
                    "robot_times, turn_limit_s, robot_delay_s, status, board, created_at, task, task_parameters, humans, state) "
                    "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                    (new_id("S-", 6), pid, position, kind, played, dumps(definition_), robots[position - 1], i1, i2, dumps(durations[0]),
                     dumps(durations[1]), settings.turn_limit_s, settings.robot_delay_s, "pending", "[]", now, task, parameters,
                     humans, start))
        return self.participant(pid)

    def participant(self, participant_id: str) -> dict:
        row = self.store.participant(participant_id)
        if row is None:
            raise SessionNotFoundError(f"no participant {participant_id!r}")
        sessions = [self.session_summary(s) for s in self.store.sessions(participant_id)]
        current = next((s["id"] for s in sessions if s["status"] != "finished"), None)
        return {"id": row["id"], "access_key": row["access_key"], "created_at": row["created_at"], "sessions": sessions, "current_session": current}

    def participant_for_key(self, key: str | None) -> dict:
        row = self.store.participant_by_key(key) if key else None
        if row is None:
            raise SessionNotFoundError("unknown participant access key")
        return self.participant(row["id"])

    def session_for(self, session_id: str, key: str | None) -> dict:
        """The session, if it belongs to the participant holding ``key`` (else not found)."""
        row = self.store.session(session_id) if isinstance(session_id, str) and _ID.match(session_id) else None
        owner = self.store.participant_by_key(key) if key else None
        if row is None or owner is None or row["participant_id"] != owner["id"]:
            raise SessionNotFoundError(f"no session {session_id!r} for this participant")
        return row

    def session_row(self, session_id: str) -> dict:
        row = self.store.session(session_id) if isinstance(session_id, str) and _ID.match(session_id) else None
        if row is None:
            raise SessionNotFoundError(f"no session {session_id!r}")
        return row

    # -- a session --------------------------------------------------------------------------
    @staticmethod
    def puzzle_of(row: Mapping) -> Puzzle:
        """The puzzle a session plays, from its row (the definition as played, JSON). Puzzles
        are immutable, so each definition is read once (bounded by :data:`PUZZLE_CACHE`)."""
        text = row["puzzle"]
        puzzle = _PUZZLES.get(text)
        if puzzle is None:
            puzzle = _PUZZLES.put(text, Puzzle.from_dict(json.loads(text), f"session {row['id']}"))
        return puzzle

    @staticmethod
    def setting_of(row: Mapping) -> RobotSetting:
        return RobotSetting.build(row["case_name"], json.loads(row["human_times"]), json.loads(row["robot_times"]), row["i1"], row["i2"])

    @classmethod
    def play_of(cls, row: Mapping) -> PuzzlePlay | TaskPlay:
        """What the session of ``row`` plays: its puzzle with its robot, or its task. A stored
        setting this hrcopt refuses (a duration of 5e-324 s stored by an older one) is a
        :class:`SessionStateError` saying so: the session cannot go on."""
        try:
            if "task" not in json.loads(row["puzzle"]):  # a puzzle's definition (its slots and cubes)
                return PuzzlePlay(cls.puzzle_of(row), cls.setting_of(row))
            from hrcopt.tasks import TASKS

            key = (TASKS.get(row["task"]), row["task"], row["task_parameters"], row["case_name"], row["humans"], row["puzzle"])
            play = _TASK_PLAYS.get(key)
            return play if play is not None else _TASK_PLAYS.put(key, TaskPlay.of_row(row))
        except (SessionStateError, UnknownNameError):  # an unknown task: the server was started without its scenario
            raise
        except HrcoptError as exc:
            raise SessionStateError(f"session {row['id']} cannot be played: its stored setting is refused ({exc}); "
                                    "the experimenter can give the participant a new one") from None

    def start(self, session_id: str) -> dict:
        """Start a pending session (the previous ones of the protocol must be finished); the
        first human turn's clock starts now. Starting an active session resumes it (after a
        reload or a crash): the current turn keeps its deadline."""
        now = self.clock()
        with self.store.transaction() as db:
            row = dict(db.execute("SELECT * FROM sessions WHERE id = ?", (session_id,)).fetchone() or {})
            if not row:
                raise SessionNotFoundError(f"no session {session_id!r}")
            if row["status"] == "finished":
                raise SessionStateError(f"session {session_id} is finished")
            if row["status"] == "active":
                db.execute("UPDATE sessions SET resumes = resumes + 1 WHERE id = ?", (session_id,))
            else:
                earlier = db.execute("SELECT id FROM sessions WHERE participant_id = ? AND position < ? AND status != 'finished' "
                                     "ORDER BY position LIMIT 1", (row["participant_id"], row["position"])).fetchone()
                if earlier is not None:
                    raise SessionStateError(f"session {session_id} comes after session {earlier[0]}, which is not finished")
                db.execute("UPDATE sessions SET status = 'active', started_at = ?, human_turn_started_at = ? WHERE id = ?",
                           (now, now, session_id))
        return self.state(session_id)

    resume = start

    def begin_turn(self, session_id: str) -> None:
        """The human's turn clock starts now. A physical robot calls it when its own turn is
        over (it has spoken, pointed and seen its instruction carried out), which takes longer
        than the session's robot delay."""
        with self.store.transaction() as db:
            changed = db.execute("UPDATE sessions SET human_turn_started_at = ? WHERE id = ? AND status = 'active'",
                                 (self.clock(), session_id)).rowcount
        if changed == 0:
            raise SessionStateError(f"session {session_id} is not active; start it first (or it is finished)")

    def state(self, session_id: str) -> dict:
        """The whole session as the experimenter sees it (see :func:`participant_view`): the
        puzzle without its solution and the board, or the task and its state; every turn, the
        clock of the current turn (``turn_starts_in_s``: until the robot's answer shows;
        ``turn_time_left_s``: then)."""
        with self.store.snapshot():
            row = self.session_row(session_id)
            play = self.play_of(row)
            position = play.position(row)
            turns = [self.turn_view(t, play) for t in self.store.turns(session_id)]
            summary = self.session_summary(row)
        now = self.clock()
        remaining = None
        if row["status"] == "active" and row["human_turn_started_at"] is not None:
            remaining = max(0.0, min(row["turn_limit_s"], row["human_turn_started_at"] + row["turn_limit_s"] - now))
        return {
            **summary, **play.view(position), "turns": turns, "next_turn": len(turns) + 1, "turn_time_left_s": remaining,
            "turn_starts_in_s": None if row["human_turn_started_at"] is None else max(0.0, row["human_turn_started_at"] - now),
        }

    @staticmethod
    def turn_view(t: Mapping, play: PuzzlePlay | TaskPlay | None = None) -> dict:
        """A recorded turn; with what the session plays, also the robot's answer explained in
        words (``robot_explains``)."""
        view = {"k": t["k"], "human_action": t["human_action"], "cube": t["human_cube"], "slot": t["human_slot"],
                "timed_out": bool(t["timed_out"]), "human_duration_s": t["human_duration_s"], "robot_action": t["robot_action"],
                "robot_cube": t["robot_cube"], "robot_slot": t["robot_slot"], "robot_says": t["robot_says"],
                "iteration_time_s": t["iteration_time_s"], "utilities": json.loads(t["utilities"]) if t["utilities"] else None,
                "t_C1": t["t_c1"], "t_C2": t["t_c2"], "robot_shown_after_s": t["robot_shown_after_s"]}
        if play is not None:
            view["robot_explains"] = play.explain(view)
        return view

    def session_summary(self, row: Mapping) -> dict:
        totals = self.store.one("SELECT COUNT(*) AS n, COALESCE(SUM(iteration_time_s), 0) AS task, "
                                "COALESCE(SUM(human_duration_s + robot_shown_after_s), 0) AS wall FROM turns WHERE session_id = ?", (row["id"],))
        return {"id": row["id"], "participant_id": row["participant_id"], "position": row["position"], "kind": row["kind"],
                "puzzle_id": row["puzzle_id"], "task": row["task"], "case": row["case_name"], "i1": row["i1"], "i2": row["i2"], "status": row["status"],
                "turn_limit_s": row["turn_limit_s"], "robot_delay_s": row["robot_delay_s"], "turns": totals["n"],
                "task_time_s": totals["task"], "wall_time_s": totals["wall"], "started_at": row["started_at"],
                "finished_at": row["finished_at"], "resumes": row["resumes"]}

    def play_turn(self, session_id: str, cube: str | None = None, slot: str | None = None, *, timeout: bool = False,
                  client_duration_s: float | None = None, expected_turn: int | None = None, action: str | None = None,
                  duration_s: float | None = None, received_at: float | None = None) -> TurnResult:
        """One iteration (Sec. 5.1.2): the human's move, the robot's decision and answer, both
        recorded in one committed row before the answer is returned. The move is a ``cube`` and
        a ``slot`` (neither: a pass) on the puzzle, the human's ``action`` in a task.

        A move arriving after the turn limit (plus a little network slack), or ``timeout``,
        is recorded as a pass ``w`` (a task's timeout action) lasting the turn limit. ``expected_turn`` (the iteration
        the page believes it plays) makes a retried request harmless: the same move for a turn
        already recorded gets the recorded answer again (``replayed``), another move or a turn
        that does not follow is refused, and nothing changes. ``duration_s``: how long the
        human's turn took as the move's source measured it (a robot loop replaying a log), in
        place of the study's clock; over the turn limit it is a turn left to the clock.

        The server is the clock: ``received_at`` (the study clock's time when the move was
        received, before any wait for the database; default now) decides the move's duration
        and whether it came in time. Measured so, a move received before its turn started (the
        robot's answer still showing, ``robot_delay_s``) is refused, and so is ``timeout``
        before the turn's stored deadline: the page's clock is not the study's."""
        received_at = self.clock() if received_at is None else received_at
        client_duration_s = given_seconds(client_duration_s, "client_duration_s")
        duration_s = given_seconds(duration_s, "duration_s")
        with self.store.transaction() as db:
            found = db.execute("SELECT * FROM sessions WHERE id = ?", (session_id,)).fetchone()
            if found is None:
                raise SessionNotFoundError(f"no session {session_id!r}")
            row = dict(found)
            if row["status"] == "pending":
                raise SessionStateError(f"session {session_id} has not started; start it first")
            k = db.execute("SELECT COUNT(*) FROM turns WHERE session_id = ?", (session_id,)).fetchone()[0] + 1
            replayed = expected_turn is not None and 1 <= expected_turn < k
            if replayed:
                recorded = db.execute("SELECT * FROM turns WHERE session_id = ? AND k = ?", (session_id, expected_turn)).fetchone()
                if not _same_move(recorded, cube, slot, timeout, action):
                    raise SessionStateError(f"turn {expected_turn} of session {session_id} is already recorded with another move; "
                                            f"the session is at turn {k}")
                k = expected_turn
            elif row["status"] == "finished":
                raise SessionStateError(f"session {session_id} is finished; no more turns")
            elif expected_turn is not None and expected_turn != k:
                raise SessionStateError(f"turn {expected_turn} does not follow: session {session_id} is at turn {k}")
            else:
                self._record_turn(db, row, k, {"cube": cube, "slot": slot, "action": action}, timeout, client_duration_s,
                                  duration_s, received_at)
        state = self.state(session_id)
        return TurnResult(state["turns"][k - 1], state, replayed=replayed)

    def _record_turn(self, db, row: dict, k: int, move: dict, timeout: bool,  # noqa: ANN001
                     client_duration_s: float | None, duration_s: float | None, now: float) -> None:
        session_id = row["id"]
        play = self.play_of(row)
        position = play.position(row)
        started = row["human_turn_started_at"] if row["human_turn_started_at"] is not None else now
        limit = row["turn_limit_s"]
        if duration_s is None:
            if now < started:
                raise SessionStateError(f"turn {k} of session {session_id} starts in {started - now:.1f} s (the robot's answer "
                                        "is still showing); nothing was recorded")
            if timeout and now < started + limit:
                raise SessionStateError(f"turn {k} of session {session_id} has {started + limit - now:.1f} s left: its time is "
                                        "not up; nothing was recorded")
        elapsed = max(0.0, now - started) if duration_s is None else duration_s
        timed_out = bool(timeout) or elapsed > limit + CLOCK_GRACE_S
        played = play.play(position, move, timed_out)
        duration = limit if timed_out else min(elapsed, limit)
        after = play.record(played.position)
        acted = played.robot_action is not None
        delay = 0.0 if not acted else (played.robot_time if row["robot_delay_s"] is None else row["robot_delay_s"])
        finished = after["complete"]
        committed = self.clock()
        values = {
            "session_id": session_id, "k": k, "human_action": played.action, "human_cube": played.cube, "human_slot": played.slot,
            "timed_out": int(timed_out), "human_duration_s": duration, "client_duration_s": client_duration_s,
            "human_time_s": played.human_time, "robot_action": played.robot_action, "robot_cube": played.robot_cube,
            "robot_slot": played.robot_slot, "robot_says": played.robot_says, "robot_time_s": played.robot_time,
            "robot_shown_after_s": delay, "iteration_time_s": played.human_time + played.robot_time,
            "utilities": None if played.utilities is None else dumps(dict(played.utilities)), "t_c1": played.t_c1,
            "t_c2": played.t_c2, "board_after": dumps(after["board"]) if isinstance(play, PuzzlePlay) else None,
            "placed_after": after["placed"], "wrong_after": after["wrong"], "turn_started_at": started, "acted_at": now,
            "committed_at": committed, "human_legal": dumps(list(played.legal)), "state_after": dumps(after["state"])}
        db.execute(f"INSERT INTO turns ({', '.join(TURN_COLUMNS)}) VALUES ({','.join('?' * len(TURN_COLUMNS))})",
                   tuple(values[c] for c in TURN_COLUMNS))
        db.execute("UPDATE sessions SET board = ?, state = ?, status = ?, finished_at = ?, human_turn_started_at = ? WHERE id = ?",
                   (dumps(after["board"]), dumps(after["state"]), "finished" if finished else "active",
                    committed if finished else None, None if finished else committed + delay, session_id))


def given_seconds(value: object, name: str) -> float | None:
    """A duration a request gives (None: not given), a number of seconds in [0, 3600]."""
    if value is None:
        return None
    try:
        seconds = float(value)
    except (TypeError, ValueError):
        raise InvalidDurationError(f"{name} must be a number of seconds, got {value!r}") from None
    if not 0 <= seconds <= 3600:
        raise InvalidDurationError(f"{name} must be in [0, 3600] s, got {value!r}")
    return seconds


def _same_move(recorded: Mapping, cube: str | None, slot: str | None, timeout: bool, action: str | None = None) -> bool:
    """Whether a request asks for the move ``recorded`` in a turn: the same cube and slot, or a
    pass for a pass (the same action, in a task). A turn the server recorded as timed out
    answers any request for it (the original request, whatever it was, arrived too late)."""
    if recorded["timed_out"]:
        return True
    if action is not None or recorded["board_after"] is None:
        return not timeout and action == recorded["human_action"]
    if recorded["human_action"] == "w":
        return cube is None and slot is None and not timeout
    return not timeout and (cube, slot) == (recorded["human_cube"], recorded["human_slot"])


_SCALARS = frozenset({str, int, float, bool, type(None)})


def participant_view(document: Mapping) -> dict:
    """``document`` (a session state, a session summary, a participant) as a participant may
    see it: without the condition (case, I1, I2) and the robot's utilities and Eq. 15 times,
    at any depth."""
    def strip(value):  # noqa: ANN001, ANN202
        if type(value) in _SCALARS:
            return value
        if isinstance(value, Mapping):
            return {k: strip(v) for k, v in value.items() if k not in EXPERIMENTER_ONLY}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return strip(document)
