"""The shapes of the service's requests and answers (pydantic), which are also its OpenAPI
description.

Requests are validated strictly: a boolean is ``true`` or ``false`` (not ``"yes"``), a number
is a JSON number (not ``"0.6"`` nor ``true``), lists have bounded lengths, strings bounded sizes,
and unknown fields are refused. The library then checks the values themselves (a probability
in [0, 1], a positive duration...) with its own messages.

The participant's answers are models too, and they have no field for what only the
experimenter may see (the case, I1, I2, the utilities, t_C1/t_C2): blinding does not rest on
remembering to delete a key.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from hrcopt.study.decisions import PAPER_STUDY_DURATIONS
from hrcopt.study.session import TURN_LIMIT_S
from hrcopt.tasks.assembly import MODEL_SET, REFERENCE_SET, STUDY_SET

Seconds = Annotated[float, Field(allow_inf_nan=False)]
Probability = Annotated[float, Field(allow_inf_nan=False, description="a probability in [0, 1]")]
Durations3 = Annotated[list[Seconds], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1, max_length=64)]
MAX_PROTOCOL_PUZZLES = 20
MAX_TURNS = 10_000

STRICT = ConfigDict(extra="forbid", strict=True)


class ErrorOut(BaseModel):
    """Every error: one sentence naming the value and what is allowed."""

    detail: str
    receipt: str | None = Field(None, description="a 503 to a turn: send it back with the same move (the time it was received)")


# -- the robot's decision ---------------------------------------------------------------------
JSONValue = Annotated[float | int | str | bool | list[float] | list[str] | None, Field()]
StateValue = Annotated[bool | int | Annotated[float, Field(allow_inf_nan=False)] | Name,
                       Field(description="a key's value: true/false, a number or a name")]


class DecideIn(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"examples": [
        {"task": "assembly", "parameters": {"human_times": [20, 0, 20], "robot_times": [60, 20, 60]}, "metrics": STUDY_SET,
         "given": {"human": "g"}},
        {"metrics": MODEL_SET, "given": {"human": "g"}, "humans": {"human": {"g": 0.8, "w": 0.1, "b": 0.1}}},
        {"metrics": REFERENCE_SET, "given": {"human": "b"}, "state": {"placed": 2, "wrong": False}},
        {"task": "handover", "metrics": "fast", "given": {"worker": "fasten"},
         "state": {"done": 0, "tool_ready": True, "misaligned": False}},
        {"task": "gutter", "metrics": "time", "given": {}, "state": {"ball_position": -0.4, "ball_velocity": 0.0, "tremor": 0.5}},
    ]})
    task: Name = Field("assembly", description="a registered task: assembly (Sec. 5), assembly-team, a scenario file's "
                                               "(hrcopt serve --scenario FILE) or a user's")
    parameters: Annotated[dict[Name, JSONValue], Field(max_length=16)] = Field(
        default_factory=dict, description="the task's parameters; assembly: human_times [g, w, b] and robot_times [g, w, c] "
                                          "in seconds (default 15, 0, 15 and 45, 0, 45), cubes, correction")
    metrics: Name = Field(description="a metric set: C1 state of the art, C2 time (Eq. 13), C3 time and errors (Eq. 14, "
                                      "needs the humans' behaviour), the task's own or a registered one")
    given: Annotated[dict[Name, Name], Field(max_length=16)] = Field(
        description="the actions played so far in the iteration, by agent, e.g. {\"human\": \"g\"}: the robot acts next "
                    "(none when the agents act at once, as in the gutter task: no one sees the others' actions)")
    humans: Annotated[dict[Name, Annotated[dict[Name, Probability], Field(max_length=64)]], Field(max_length=16)] | None = Field(
        None, description="the humans' action probabilities, e.g. {\"human\": {\"g\": 0.8, \"w\": 0.1, \"b\": 0.1}} (Sec. 5.4.1)")
    state: Annotated[dict[Name, StateValue], Field(max_length=16)] | None = Field(
        None, description="the task's state at the iteration's start as the task writes it (hrcopt.core.write_state), "
                          "a key left out taking its initial value; assembly: {\"placed\": 1, \"wrong\": false} (cubes "
                          "correctly placed, 0..cubes, and below cubes with a wrong cube on the board); a scenario file's "
                          "task: {\"done\": 1, \"tool_ready\": true} (units done, 0..units, and each flag of [task] "
                          "true or false); gutter: ball_position (m), ball_velocity (m/s), tremor (the human's draw). "
                          "Default: the initial state")


class Tie(BaseModel):
    rule: str = Field(description="the tie-break rule that chose: first, prefer-wait, random or [action, ...]")
    branches: dict[str, float] = Field(description="U (Eq. 12) of each equally good legal action")


class DecideOut(BaseModel):
    task: str
    metrics: str
    agent: str = Field(description="the agent whose action is decided")
    action: str = Field(description="its action (A)_opt of Eq. 6; assembly robot: g place a cube, w wait, c correct")
    given: dict[str, str]
    utilities: dict[str, float] = Field(description="U of each action of the agent (Eq. 12)")
    alternatives: list[str] = Field(description="every equally good legal action")
    quantities: dict[str, float] = Field(description="what the metric set read (t_C1, t_C2 of Eq. 15 for C3)")
    tie: Tie | None = Field(None, description="when a tie decided the action: the rule and each tied branch's utility")


# -- the service ------------------------------------------------------------------------------
class DatabaseHealth(BaseModel):
    writable: bool = Field(description="whether a turn could be recorded now")
    reason: str | None = Field(description="why not, when not writable")
    journal_mode: str | None = Field(description="SQLite journal mode (wal)")


class HealthOut(BaseModel):
    ok: bool = Field(description="the service answers (the robot's decision does not need the database)")
    database: DatabaseHealth


# -- the participant --------------------------------------------------------------------------
class ParticipantSession(BaseModel):
    """A session as its participant sees it: no case, no I1/I2."""

    id: str
    participant_id: str
    position: int
    kind: Literal["training", "study"]
    puzzle_id: str = Field(description="the puzzle played, or the task's name")
    task: str = Field(description="the task played: assembly for a puzzle, or a scenario file's or registered task")
    status: Literal["pending", "active", "finished"]
    turn_limit_s: float
    robot_delay_s: float | None
    turns: int
    task_time_s: float = Field(description="accounted task time so far (Table 3), seconds")
    wall_time_s: float
    started_at: float | None
    finished_at: float | None
    resumes: int


class MeOut(BaseModel):
    id: str
    access_key: str
    created_at: float
    sessions: list[ParticipantSession]
    current_session: str | None


class CubeView(BaseModel):
    name: str
    colour: str = Field(description="#rrggbb")
    label_colour: str = Field(description="#000000 or #ffffff, whichever has the higher contrast (>= 4.5:1)")


class PuzzleView(BaseModel):
    """The puzzle without its solution."""

    id: str
    name: str
    kind: str
    size: int
    slots: list[str]
    cubes: list[CubeView]


class BoardPosition(BaseModel):
    slot: str
    cube: str
    right: bool


class BoardView(BaseModel):
    positions: list[BoardPosition]
    free_cubes: list[str]
    empty_slots: list[str]
    placed: int
    wrong: int
    complete: bool


class TaskFlag(BaseModel):
    name: str
    label: str = Field(description="the flag's name in words")
    set: bool


class TaskAction(BaseModel):
    name: str
    description: str = Field(description="the action in words (the scenario file's description, or its name)")
    legal: bool = Field(description="whether the human may play it now")


class TaskView(BaseModel):
    """A task's state as the participant sees it: the units done, the flags, the human's actions."""

    name: str
    description: str
    units: int = Field(description="units to complete")
    done: int = Field(description="units done")
    complete: bool
    human: str = Field(description="the participant's agent")
    robot: str = Field(description="the robot's agent")
    flags: list[TaskFlag]
    actions: list[TaskAction]


class TurnView(BaseModel):
    """A recorded turn as the participant sees it: no utilities, no t_C1/t_C2."""

    k: int
    human_action: str = Field(description="the human's action: g, w or b on the puzzle; a task's own")
    cube: str | None
    slot: str | None
    timed_out: bool
    human_duration_s: float
    robot_action: str | None = Field(description="the robot's action (g, w or c on the puzzle); null: the human completed the task")
    robot_cube: str | None
    robot_slot: str | None
    robot_says: str | None = Field(description="what the robot says (its instruction, as Nao spoke it)")
    robot_explains: str | None = Field(description="what the robot did and why, for a board that already shows it")
    iteration_time_s: float
    robot_shown_after_s: float


class SessionState(ParticipantSession):
    puzzle: PuzzleView | None = Field(None, description="a puzzle session: the puzzle")
    board: BoardView | None = Field(None, description="a puzzle session: the board")
    task_state: TaskView | None = Field(None, description="a task session: the task and its state")
    turns: list[TurnView]  # type: ignore[assignment]
    next_turn: int
    turn_time_left_s: float | None = Field(description="seconds left in the current human turn (the server's deadline)")
    turn_starts_in_s: float | None = Field(description="seconds until the current human turn starts (the robot's answer shows)")


class TurnIn(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, populate_by_name=True)
    turn: int = Field(ge=1, le=MAX_TURNS, description="the iteration the page plays (from 1): the same request again gets the "
                                                        "recorded answer, another move for a recorded turn or a turn that does "
                                                        "not follow is refused (409)")
    cube: Name | None = None
    slot: Name | None = None
    action: Name | None = Field(None, description="in a task session: the human's action (one of the task's legal ones)")
    pass_: bool = Field(False, alias="pass", description="pass the turn (w)")
    timeout: bool = Field(False, description="the turn clock ran out: recorded as a pass (refused, 409, before the turn's stored "
                                             "deadline)")
    client_duration_s: Seconds | None = Field(None, ge=0, le=3600, description="the page's measure of the human's duration")
    receipt: Annotated[str, Field(max_length=128)] | None = Field(
        None, description="the receipt of a 503 answer to this move, sent back with the same move: the move keeps the time "
                          "the server first received it")


class TurnAnswer(BaseModel):
    turn: TurnView
    state: SessionState
    replayed: bool = Field(description="true: the turn had been recorded already; this is its answer again")


# -- the experimenter -------------------------------------------------------------------------
class ParticipantIn(BaseModel):
    model_config = STRICT
    task: Name | None = Field(None, description="a task to play instead of the puzzles: a scenario file's (hrcopt serve "
                                                "--scenario FILE) or a registered one")
    parameters: Annotated[dict[Name, JSONValue], Field(max_length=16)] = Field(
        default_factory=dict, description="the task's parameters (e.g. units)")
    humans: Annotated[dict[Name, Annotated[dict[Name, Probability], Field(max_length=64)]], Field(max_length=16)] | None = Field(
        None, description="a task: the robot's model of the humans (agent -> action -> probability); default the task's behaviour")
    sessions: int | None = Field(None, ge=1, le=100, description="a task: how many sessions of it (default 3)")
    timeout_action: Name | None = Field(None, description="a task: the human's action when the turn clock runs out (default wait)")
    case: Name | None = Field(None, description="the robot's metric set: C1, C2 (the puzzle's default), C3 (needs i1, i2), a "
                                                "task's own (its file's default) or a registered one")
    i1: Probability | None = None
    i2: Probability | None = None
    human_times: Durations3 = list(PAPER_STUDY_DURATIONS.human)
    robot_times: Durations3 = list(PAPER_STUDY_DURATIONS.robot)
    turn_limit_s: Seconds = TURN_LIMIT_S
    robot_delay_s: Seconds | None = Field(None, description="seconds before the robot's answer shows; null: the server's default")
    puzzles: Annotated[list[Name], Field(max_length=MAX_PROTOCOL_PUZZLES)] | None = Field(
        None, description="explicit protocol; default: 2 training puzzles then 3 drawn from the five")
    seed: int | None = Field(None, ge=0, le=2**63 - 1, description="seed of the random draw of the protocol")
