"""What a study session plays, behind one interface for the session code
(:mod:`hrcopt.study.session`): the paper's puzzle on its concrete board (:class:`PuzzlePlay`),
or any task of the task protocol through its state (:class:`TaskPlay`: a scenario file's task,
a registered one).

A play turns one human move into a :class:`PlayedTurn`: the human's action (checked against
what is possible now), the robot's decision and its answer, the accounted times of the moves
(the task's, through its turn loop :class:`~hrcopt.core.task.Turn`) and the position after it.
The session code records it; nothing here reads a clock or a database.

* The puzzle: a move is a cube and a slot, or a pass (``w``); the robot (d_{M,S} of the
  session's case, :mod:`hrcopt.study.decisions`) knows the solution and its answer is made
  concrete on the board (:mod:`hrcopt.study.puzzles`).
* A task: a move is one of the human's legal actions, by name; the robot agent decides by
  :func:`hrcopt.tasks.decisions.decide` (d_{M,S}, Eq. 6, under the session's metric set, with
  the session's model of the humans for a metric set that reads quantities, Eq. 15) and its
  answer is its action, said in the words of the action's description. The task's state is
  kept as the task writes it (:func:`hrcopt.core.task.write_state`: a scenario's units done
  and flags, ``{"done": 1, "tool_ready": true}``).

The study plays tasks of one human agent, who acts first in a sequential iteration, and one
robot agent (the puzzle's shape; a participant is one human).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from hrcopt.core.task import Turn, read_state, write_state
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.humans import ActionDistribution
from hrcopt.study.colours import label_colour
from hrcopt.study.decisions import RobotSetting
from hrcopt.study.puzzles import InvalidMoveError, Puzzle, PuzzleBoard
from hrcopt.tasks.assembly import AssemblyTask, PlayedIteration, replay

#: the task name a puzzle session records (the puzzle is the assembly task of Sec. 5)
PUZZLE_TASK = "assembly"


@dataclass(frozen=True)
class PlayedTurn:
    """One turn as played: the human's ``action`` (its ``cube`` and ``slot`` on the puzzle's
    board), the actions the human could play (``legal``), the robot's answer (``robot_action``
    None: the human's move completed the task), the robot's decision (``utilities`` of its
    actions, Eq. 12; ``t_c1``, ``t_c2`` of Eq. 15 when read), the accounted times of the two
    moves and the ``position`` after the turn."""

    action: str
    legal: tuple[str, ...]
    position: Any
    human_time: float
    robot_time: float = 0.0
    cube: str | None = None
    slot: str | None = None
    robot_action: str | None = None
    robot_cube: str | None = None
    robot_slot: str | None = None
    robot_says: str | None = None
    utilities: Mapping[str, float] | None = None
    t_c1: float | None = None
    t_c2: float | None = None


# -- the puzzle ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class PuzzlePlay:
    """The paper's puzzle (Sec. 5.3): ``puzzle`` on its board, the robot of ``setting``."""

    puzzle: Puzzle
    setting: RobotSetting

    @property
    def task(self) -> AssemblyTask:
        """The assembly task of this puzzle's size (every robot action legal: a metric set may
        leave an error for the human to find)."""
        return AssemblyTask(self.setting.durations, self.puzzle.size, "deferred")

    @property
    def size(self) -> int:
        """The puzzle's cubes."""
        return self.puzzle.size

    def under(self, case: str) -> PuzzlePlay:
        """The same puzzle with the robot of metric set ``case`` (the same durations; the
        session's human model if ``case`` reads quantities, Eq. 15)."""
        from hrcopt.metrics import get_metric_set

        needs_model = bool(get_metric_set(case).quantities)
        if needs_model and self.setting.model is None:
            raise InvalidGameError(f"no human model (I1, I2) was recorded: the session cannot be played under {case}, which "
                                   "reads quantities computed from it (Eq. 15)")
        return PuzzlePlay(self.puzzle, RobotSetting(case, self.setting.durations, self.setting.model if needs_model else None))

    def replay(self, actions: Sequence[str]) -> tuple[list[PlayedIteration], int]:
        """The recorded human ``actions`` against this robot until the puzzle is complete
        (Table 3, :func:`hrcopt.tasks.assembly.replay`); if they run out first, continued with
        good actions, the paper's assumption ("if the human does the good action once, they
        will continue to do it each time"), and how many were assumed."""
        for assumed in range(self.size + 1):
            try:
                return replay(self.setting.robot, [*actions, *["g"] * assumed], cubes=self.size), assumed
            except InvalidGameError:
                continue
        raise InvalidGameError(f"the recorded actions {''.join(actions)!r} cannot complete a {self.size}-cube puzzle under "
                               f"{self.setting.case}")

    def position(self, row: Mapping) -> PuzzleBoard:
        """The board after the session's last turn."""
        return PuzzleBoard.from_positions(self.puzzle, json.loads(row["board"]))

    def human_legal(self, board: PuzzleBoard) -> tuple[str, ...]:
        return board.human_actions()

    def play(self, board: PuzzleBoard, move: Mapping[str, Any], timed_out: bool) -> PlayedTurn:
        """``move``: ``cube`` and ``slot`` (both None: a pass); ``timed_out``: a pass."""
        legal = board.human_actions()
        cube, slot = (None, None) if timed_out else (move.get("cube"), move.get("slot"))
        if move.get("action") is not None:
            raise InvalidMoveError("a move on the puzzle is a cube and a slot (or a pass), not an action name")
        human = board.classify(cube, slot)
        start = board.abstract(self.task)
        if human != "w":
            board = board.place(cube, slot)  # type: ignore[arg-type]
        turn = Turn.begin(start).play(human)
        robot_move, decision = None, None
        if not turn.over:
            decision = self.setting.decide(human)
            robot_move = board.robot_move(decision.robot_action)
            board = board.after_robot(robot_move)
            turn = turn.play(decision.robot_action)
        if turn.state.complete != board.complete:
            raise InvalidGameError(f"{self.puzzle.id}: the board and the task disagree on completion")  # pragma: no cover
        moves = turn.record().moves
        return PlayedTurn(human, legal, board, moves[0].duration, moves[1].duration if len(moves) > 1 else 0.0, cube, slot,
                          None if robot_move is None else robot_move.action, None if robot_move is None else robot_move.cube,
                          None if robot_move is None else robot_move.slot, None if robot_move is None else robot_move.says,
                          None if decision is None else decision.utilities, None if decision is None else decision.t_c1,
                          None if decision is None else decision.t_c2)

    def record(self, board: PuzzleBoard) -> dict[str, Any]:
        """The position's columns: the board, the cubes placed and wrong, the task's state."""
        abstract = board.abstract(self.task)
        return {"board": [list(p) for p in board.positions], "placed": board.placed, "wrong": len(board.wrong),
                "state": {"placed": abstract.placed, "wrong": abstract.wrong}, "complete": board.complete}

    def view(self, board: PuzzleBoard) -> dict[str, Any]:
        cubes = [{"name": c.name, "colour": c.colour, "label_colour": label_colour(c.colour)} for c in self.puzzle.cubes]
        return {"puzzle": self.puzzle.as_dict() | {"cubes": cubes}, "board": board.as_dict()}

    def explain(self, turn: Mapping) -> str | None:
        """The robot's answer of a recorded ``turn`` in words, for a board that already shows it:
        what the robot did and why, from what happened on the board (never from the condition).
        None when the human's move completed the puzzle (the robot did not act)."""
        action, cube, slot = turn["robot_action"], turn["robot_cube"], turn["robot_slot"]
        if action is None:
            return None
        human = turn["human_action"]
        before = "Time was up, so your turn passed. " if turn["timed_out"] else ""
        if action == "c":
            if cube is None:
                return before + "The robot found no cube to take off."
            if self.puzzle.cube(cube).slot != slot:
                return before + f"The {cube} cube was not in its place, so the robot took it off slot {slot}."
            return before + f"The robot took the {cube} cube off slot {slot}."
        if action == "g":
            if cube is None:
                return before + "The robot had no cube to place."
            if human == "w":
                return before + ("The robot" if turn["timed_out"] else "You passed, so the robot") + \
                    f" put the {cube} cube in its place, slot {slot}."
            if human == "g":
                return before + f"Your {turn['cube']} cube is in its place, and the robot put the {cube} cube in its place, slot {slot}."
            return before + f"The robot put the {cube} cube in its place, slot {slot}."
        if human == "g":
            return before + f"Your {turn['cube']} cube is in its place, so the robot passes its turn and lets you go on."
        if human == "w":
            return before + "The robot passes its turn too."
        return before + "The robot passes its turn."


# -- any task -----------------------------------------------------------------------------------
def _words(name: str) -> str:
    return name.replace("_", " ")


def _sentence(text: str) -> str:
    text = text.strip()
    return text[:1].upper() + text[1:] + ("" if text.endswith((".", "!", "?")) else ".")


@dataclass(frozen=True)
class TaskSetting:
    """What a task session plays: the registered ``task`` (a scenario file's, by its name) made
    with ``parameters``, the robot's metric set ``metrics`` (the task's own or a registered
    one), its model of the humans (``humans``: agent -> action -> probability; default: the
    task's behaviour) and the human's action recorded when the turn clock runs out
    (``timeout_action``; default: the human's ``wait`` or ``w``). Checked when made."""

    task: str
    metrics: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    humans: Mapping[str, Mapping[str, float]] | None = None
    timeout_action: str | None = None

    def __post_init__(self) -> None:
        play = TaskPlay.build(self.task, dict(self.parameters), self.metrics, self.humans, self.timeout_action)
        object.__setattr__(self, "parameters", dict(self.parameters))
        object.__setattr__(self, "metrics", play.metrics_name)
        object.__setattr__(self, "humans", play.humans_document)
        object.__setattr__(self, "timeout_action", play.timeout_action)

    @property
    def play(self) -> TaskPlay:
        return TaskPlay.build(self.task, dict(self.parameters), self.metrics, self.humans, self.timeout_action)

    # what a session row needs, as the puzzle's RobotSetting gives it
    @property
    def case(self) -> str:
        return self.metrics


def timeout_action_of(actions: Sequence[str]) -> str | None:
    """The human's action a turn left to the clock is recorded as, by default: ``wait`` or
    ``w`` (the pass), None when the human has neither."""
    return next((a for a in ("wait", "w") if a in actions), None)


@dataclass(frozen=True, eq=False)
class TaskPlay:
    """A task of the task protocol played by one participant (its human agent) with the robot;
    see the module docstring. Made by :meth:`build` (or from a session's row, :meth:`of_row`)."""

    name: str
    parameters: Mapping[str, Any]
    task: Any
    metrics: Any
    humans: Mapping[str, Any]
    humans_document: Mapping[str, Mapping[str, float]]
    timeout_action: str

    @classmethod
    def build(cls, name: str, parameters: Mapping[str, Any], metrics: str, humans: Mapping[str, Mapping[str, float]] | None,
              timeout_action: str | None) -> TaskPlay:
        from hrcopt.metrics import get_metric_set
        from hrcopt.tasks import TASKS, get_task

        if name not in TASKS:
            raise UnknownNameError(f"task {name!r} is not registered here; a scenario file's task is registered by reading "
                                   f"the file (--scenario FILE); registered: {', '.join(sorted(TASKS))}")
        task = get_task(name, **dict(parameters))
        agents = tuple(task.agents)
        if task.order != "sequential" or len(agents) != 2 or agents[0].kind != "human" or agents[1].kind != "robot":
            shape = ", ".join(f"{a.name} ({a.kind})" for a in agents)
            raise InvalidGameError(f"a study plays a task of one human who acts first and one robot, in sequence; task {name!r} "
                                   f"has {shape} ({task.order})")
        human = agents[0]
        chosen = get_metric_set(metrics, task)
        if humans is None:
            document = {a: dict(m.probabilities) for a, m in dict(task.behaviour).items() if hasattr(m, "probabilities")}
        else:
            document = {a: dict(p) for a, p in dict(humans).items()}
        unknown = [a for a in document if a != human.name]
        if unknown:
            raise InvalidGameError(f"a model of the humans is given for {unknown[0]!r}; the task's human is {human.name!r}")
        models = {a: ActionDistribution(p) for a, p in document.items()}
        if timeout_action is None:
            timeout_action = timeout_action_of(human.action_names)
            if timeout_action is None:
                raise InvalidGameError(f"task {name!r}: the human {human.name!r} has no action 'wait': say which of its actions "
                                       f"({', '.join(human.action_names)}) a turn left to the clock is")
        human.action(timeout_action)
        return cls(name, dict(parameters), task, chosen, models, document, timeout_action)

    @classmethod
    def of_row(cls, row: Mapping) -> TaskPlay:
        definition = json.loads(row["puzzle"])
        humans = json.loads(row["humans"]) if row["humans"] else {}
        return cls.build(row["task"], json.loads(row["task_parameters"]), row["case_name"], humans, definition["timeout_action"])

    @property
    def metrics_name(self) -> str:
        return self.metrics.name

    @property
    def human(self) -> Any:
        return self.task.agents[0]

    @property
    def robot(self) -> Any:
        return self.task.agents[1]

    def definition(self) -> dict[str, Any]:
        """What is played, as recorded in the session (``sessions.puzzle``) and in the puzzles
        table: the task, its parameters, its agents' actions and their descriptions."""
        return {"id": self.name, "task": self.name, "parameters": dict(self.parameters), "units": self.units,
                "flags": list(self.flags), "timeout_action": self.timeout_action, "description": self.description,
                "agents": [{"name": a.name, "kind": a.kind, "actions": [{"name": x.name, "description": x.description,
                                                                          "duration": x.duration} for x in a.actions]}
                           for a in self.task.agents]}

    @property
    def units(self) -> int:
        return int(getattr(self.task, "units", 0))

    size = units

    def under(self, metrics: str) -> TaskPlay:
        """The same task, parameters and model of the humans with the robot of metric set
        ``metrics``."""
        return TaskPlay.build(self.name, self.parameters, metrics, self.humans_document, self.timeout_action)

    def replay(self, actions: Sequence[str]) -> tuple[list[PlayedIteration], int]:
        """The recorded human ``actions`` played again from the task's first state against this
        robot, by the session's own turn (:meth:`play`), until the task is complete (Table 3's
        deduced run). If they run out first, they are continued with the human's good action,
        the paper's assumption ("if the human does the good action once, they will continue to
        do it each time"): the legal one completing the most units (N_c of Eq. 15); the second
        value says how many were assumed."""
        state, rows, assumed = self.task.initial_state(), [], 0
        while not state.complete:
            if len(rows) < len(actions):
                action = actions[len(rows)]
            elif assumed <= self.units:
                action = max(self.human_legal(state), key=lambda a: self.human.action(a).units)
                assumed += 1
            else:
                raise InvalidGameError(f"the recorded actions {', '.join(actions)} and {assumed - 1} good ones after them do not "
                                       f"complete task {self.name!r} under {self.metrics_name}")
            try:
                played = self.play(state, {"action": action}, False)
            except InvalidMoveError as exc:
                raise InvalidGameError(f"turn {len(rows) + 1} under {self.metrics_name}: {exc}") from None
            rows.append(PlayedIteration(action, played.robot_action, played.human_time + played.robot_time))
            state = played.position
        return rows, assumed

    @property
    def flags(self) -> tuple[str, ...]:
        """The state's yes/no components (a scenario's flags), as the task writes its state."""
        return tuple(k for k, v in write_state(self.task, self.task.initial_state()).items() if isinstance(v, bool))

    @property
    def description(self) -> str:
        return getattr(self.task, "description", "") or _words(self.name)

    def position(self, row: Mapping) -> Any:
        """The task's state after the session's last turn."""
        return read_state(self.task, json.loads(row["state"])) if row["state"] else self.task.initial_state()

    def human_legal(self, state: Any) -> tuple[str, ...]:
        return tuple(state.legal_actions(0))

    def play(self, state: Any, move: Mapping[str, Any], timed_out: bool) -> PlayedTurn:
        """``move``: ``action``, one of the human's legal actions; ``timed_out``: the timeout
        action."""
        from hrcopt.tasks.decisions import decide

        if move.get("cube") is not None or move.get("slot") is not None:
            raise InvalidMoveError(f"a move in task {self.name!r} is one of the human's actions, not a cube and a slot")
        legal = self.human_legal(state)
        action = self.timeout_action if timed_out else move.get("action")
        if action not in legal:
            raise InvalidMoveError(f"{_words(self.human.name)} cannot {action!r} now; possible: {', '.join(legal)}"
                                   if action is not None else f"a move in task {self.name!r} names the human's action, one of "
                                                              f"{', '.join(legal)}")
        turn = Turn.begin(state).play(action)
        decision = None
        if not turn.over:
            decision = decide(self.task, self.metrics, {self.human.name: action}, self.humans, state)
            turn = turn.play(decision.action)
        moves = turn.record().moves
        robot_action = None if decision is None else decision.action
        quantities = {} if decision is None else decision.quantities
        return PlayedTurn(action, legal, turn.state, moves[0].duration, moves[1].duration if len(moves) > 1 else 0.0,
                          robot_action=robot_action, robot_says=None if robot_action is None else self.says(robot_action),
                          utilities=None if decision is None else decision.utilities,
                          t_c1=quantities.get("t_C1"), t_c2=quantities.get("t_C2"))

    def says(self, action: str) -> str:
        """What the robot says it does: its action's description (or its name)."""
        a = self.robot.action(action)
        return _sentence(f"I {a.description}" if a.description else f"I {_words(a.name)}")

    def action_words(self, agent: Any, action: str) -> str:
        a = agent.action(action)
        return a.description or _words(a.name)

    def record(self, state: Any) -> dict[str, Any]:
        document = write_state(self.task, state)
        return {"board": [], "placed": int(document.get("done", 0)), "wrong": None, "state": document, "complete": state.complete}

    def view(self, state: Any) -> dict[str, Any]:
        """The state as the participant sees it: the units done, the flags, the human's possible
        actions (with their descriptions)."""
        document = write_state(self.task, state)
        legal = set(self.human_legal(state)) if not state.complete else set()
        return {"task_state": {"name": self.name, "description": self.description, "units": self.units,
                         "done": int(document.get("done", 0)), "complete": bool(state.complete),
                         "human": self.human.name, "robot": self.robot.name,
                         "flags": [{"name": f, "label": _words(f), "set": bool(document.get(f, False))} for f in self.flags],
                         "actions": [{"name": a.name, "description": a.description or _words(a.name), "legal": a.name in legal}
                                     for a in self.human.actions]}}

    def explain(self, turn: Mapping) -> str | None:
        """The robot's answer of a recorded ``turn`` in words: what it did, in its action's
        description, after what the human did. None when the human's action completed the task."""
        action = turn["robot_action"]
        if action is None:
            return None
        before = "Time was up, so your turn passed. " if turn["timed_out"] else ""
        robot = _words(self.robot.name)
        did = self.action_words(self.robot, action)
        human = self.action_words(self.human, turn["human_action"])
        return before + _sentence(f"after your action ({human}), the {robot} chose to {did}")


__all__ = ["PUZZLE_TASK", "PlayedTurn", "PuzzlePlay", "TaskPlay", "TaskSetting", "timeout_action_of"]
