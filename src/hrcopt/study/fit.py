"""The human model of a study, fitted from its records: ``hrcopt study fit``.

Sec. 5.4.1 models the participant as drawing each action i.i.d. with probabilities (I1, I2, I3)
that vary between participants; Sec. 5.3 records real participants (the web sessions and the
robot-loop sessions land in the same tables). This module reads the recorded turns (a study
database, or a CSV of turns for any task) and fits, with :mod:`hrcopt.humans.fitting` and
:mod:`hrcopt.humans.durations`:

* the population's Dirichlet over the action probabilities (hierarchical Dirichlet-multinomial)
  and each participant's posterior, with credible intervals;
* a lognormal duration per action (the measured decision time), checked;
* a learning test (does I1 move with the turn index, or with the puzzle order?);
* posterior-predictive checks;

and makes the result a :class:`~hrcopt.humans.population.PopulationModel`, the file that
``simulate``, ``optimize``, ``compare``, ``serve``, scenario files and ``study predict`` read.

Which turns count. A turn counts towards the action probabilities only if every action was
possible on the board before it: on the last empty slot of a puzzle no error can be made (the
only free cube goes to its own slot), so the choice there is between g and w only, and its
likelihood theta_a / (theta_g + theta_w) is not the Dirichlet's. Leaving such turns out keeps
every retained factor theta_a (each turn's legal set depends only on the past), so the
posterior stays the exact conjugate one, at the price of those turns' information; their number
is reported. A turn not played in time counts as the pass the robot answered (``w``): the model
is of the task's actions as the robot sees them; the number of timeouts is reported. Durations
are those of the moves played in time (a timeout is not a move's duration).
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hrcopt.humans.durations import LognormalFit, fit_lognormal
from hrcopt.humans.fitting import (
    DEFAULT_LEVEL,
    FitError,
    LearningTest,
    PopulationPosterior,
    PredictiveCheck,
    fit_population,
    learning_test,
    posterior_predictive,
)
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS
from hrcopt.humans.population import (
    ParticipantPosterior,
    PopulationModel,
    population_document,
)
from hrcopt.study.puzzles import Puzzle, PuzzleBoard
from hrcopt.study.plays import timeout_action_of
from hrcopt.study.session import CLOCK_GRACE_S
from hrcopt.study.storage import StudyStore
from hrcopt.tasks.assembly import AssemblyTask, Durations

__all__ = ["StudyFit", "Turn", "TurnData", "fit_stages", "fit_study", "legal_actions", "turns_from_csv", "turns_from_store"]

KINDS = ("training", "study")


@dataclass(frozen=True)
class Turn:
    """One recorded human turn: who, where in the protocol (``position``: the puzzle's order,
    from 1; ``k``: the turn within the session, from 1), the action, the actions the board left
    possible (``legal``), the measured duration and whether the turn ran out of time; a
    duration at ``limit_s`` or more is censored (the move came in the grace of
    ``grace_s``)."""

    participant: str
    session: str
    position: int
    puzzle: str
    kind: str
    k: int
    action: str
    legal: tuple[str, ...]
    duration_s: float | None = None
    timed_out: bool = False
    limit_s: float | None = None
    grace_s: float = 0.0


@dataclass(frozen=True)
class TurnData:
    """The turns of a study for one human agent with ``actions``; ``study`` holds the accounted
    durations and puzzles of the sessions (the study database's), ``source`` where they came from."""

    actions: tuple[str, ...]
    turns: tuple[Turn, ...]
    source: Mapping[str, Any] = field(default_factory=dict)
    study: Mapping[str, Any] = field(default_factory=dict)
    human: str = "human"
    task: str | None = None
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        where = self.source.get("path", "the data")
        if not self.turns:
            raise FitError(f"no recorded turn to fit in {where}")
        unknown = [a for a in dict.fromkeys(t.action for t in self.turns) if a not in self.actions]
        if unknown:
            raise FitError(f"action {unknown[0]!r} was recorded; expected one of {', '.join(self.actions)}")
        seen: set[tuple[str, int]] = set()
        for t in self.turns:
            if (t.session, t.k) in seen:
                raise FitError(f"{where}: turn {t.k} of session {t.session!r} is recorded twice: a turn is one row")
            seen.add((t.session, t.k))

    @property
    def participants(self) -> list[str]:
        return list(dict.fromkeys(t.participant for t in self.turns))

    def full_choice(self, turn: Turn) -> bool:
        return set(turn.legal) >= set(self.actions)


# -- reading a study database -------------------------------------------------------------------
def legal_actions(board: PuzzleBoard) -> tuple[str, ...]:
    """The human actions a concrete board allows (:meth:`PuzzleBoard.human_actions`)."""
    return board.human_actions()


def _human_of(session: Mapping, definition: Mapping) -> tuple[str, tuple[str, ...]]:
    """The human agent of a session and its actions, in the task's order: a task's, from its
    recorded definition; the puzzle's, from the assembly task."""
    if "task" in definition:
        human = definition["agents"][0]
        return human["name"], tuple(a["name"] for a in human["actions"])
    agent = AssemblyTask(Durations(tuple(json.loads(session["human_times"])), tuple(json.loads(session["robot_times"])))).agents[0]
    return agent.name, agent.action_names


def study_tasks(store: StudyStore, kinds: Iterable[str] = KINDS) -> list[str]:
    """The tasks of the sessions of ``kinds`` that have turns, in the order first played."""
    rows = store.query("SELECT s.task AS task, MIN(s.created_at) AS t FROM sessions s WHERE s.kind IN (%s) AND EXISTS "
                       "(SELECT 1 FROM turns WHERE session_id = s.id) GROUP BY s.task ORDER BY t" % ",".join("?" * len(tuple(kinds))),
                       tuple(kinds))
    return [r["task"] for r in rows]


def turns_from_store(store: StudyStore, kinds: Iterable[str] = KINDS, task: str | None = None) -> TurnData:
    """The human turns of every session (finished or not) of the given ``kinds`` of a study
    database: web sessions and robot-loop sessions alike (the same tables), of one ``task``
    (default: the only one played; the puzzle's sessions are task ``assembly``). Each turn's
    possible actions are the recorded ones (a puzzle turn of schema 1 has none recorded: they
    are read from its board)."""
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise FitError(f"unknown session kind {bad[0] if bad else kinds!r}; expected training and/or study")
    turns: list[Turn] = []
    human_times: Counter = Counter()
    robot_times: Counter = Counter()
    parameters: Counter = Counter()
    puzzles: dict[str, dict] = {}
    cases: Counter = Counter()
    sessions = 0
    human, actions = "human", None
    with store.snapshot():
        played = study_tasks(store, kinds)
        if task is None:
            if len(played) > 1:
                raise FitError(f"the study has sessions of the tasks {', '.join(played)}; say which task to fit")
            task = played[0] if played else "assembly"
        elif task not in played:
            raise FitError(f"no recorded turn of task {task!r} in {store.path}; its tasks: {', '.join(played) or 'none'}")
        for s in store.sessions():
            if s["kind"] not in kinds or s["task"] != task:
                continue
            rows = store.turns(s["id"])
            if not rows:
                continue
            sessions += 1
            definition = json.loads(s["puzzle"])
            human, actions = _human_of(s, definition)
            human_times[tuple(json.loads(s["human_times"]))] += 1
            robot_times[tuple(json.loads(s["robot_times"]))] += 1
            parameters[s["task_parameters"]] += 1
            cases[s["case_name"]] += 1
            size = definition["units"] if "task" in definition else len(definition["cubes"])
            entry = puzzles.setdefault(s["puzzle_id"], {"id": s["puzzle_id"], "kind": s["kind"], "cubes": size, "sessions": 0})
            entry["sessions"] += 1
            board = None if "task" in definition else Puzzle.from_dict(definition, f"session {s['id']}").empty_board()
            for t in rows:
                legal = tuple(json.loads(t["human_legal"])) if t["human_legal"] else legal_actions(board)  # type: ignore[arg-type]
                turns.append(Turn(s["participant_id"], s["id"], int(s["position"]), s["puzzle_id"], s["kind"], int(t["k"]),
                                  t["human_action"], legal, float(t["human_duration_s"]), bool(t["timed_out"]),
                                  float(s["turn_limit_s"]), CLOCK_GRACE_S))
                if board is not None:
                    board = PuzzleBoard.from_positions(board.puzzle, json.loads(t["board_after"]))
    study = {}
    if human_times:
        study = {"human_times": list(human_times.most_common(1)[0][0]), "robot_times": list(robot_times.most_common(1)[0][0]),
                 "puzzles": sorted(puzzles.values(), key=lambda p: (p["kind"] != "study", p["id"])), "cases": dict(cases),
                 "sessions": sessions, "task_parameters": json.loads(parameters.most_common(1)[0][0])}
    return TurnData(actions or HUMAN_ACTIONS, tuple(turns), {"kind": "study-database", "path": store.path, "kinds": list(kinds)},
                    study, human, task)


# -- reading a CSV of turns ----------------------------------------------------------------------------
CSV_COLUMNS = {
    "participant": ("participant", "participant_id"),
    "session": ("session", "session_id"),
    "position": ("position", "puzzle_order"),
    "puzzle": ("puzzle", "puzzle_id"),
    "kind": ("kind",),
    "k": ("k", "turn"),
    "action": ("action", "human_action"),
    "legal": ("legal", "legal_actions"),
    "duration_s": ("duration_s", "human_duration_s"),
    "timed_out": ("timed_out",),
    "limit_s": ("limit_s", "turn_limit_s"),
    "grace_s": ("grace_s",),
}


def turns_from_csv(path: str | Path, actions: Sequence[str] | None = None, human: str = "human") -> TurnData:
    """The turns of a CSV file, one row per human turn, for any task. Columns (header names;
    only ``participant`` and ``action`` are required): ``participant``, ``session`` (default: the
    participant), ``position`` (the puzzle's order), ``puzzle``, ``kind``, ``k`` (the turn within
    the session; default: the row order), ``action``, ``legal`` (the actions possible at that
    turn, separated by ``|``; default: all), ``duration_s``, ``timed_out`` (0/1), ``limit_s``
    (the turn limit), ``grace_s`` (the grace after the limit within which a move still counts:
    such a move is censored, recorded as lasting at least the limit). ``actions``: the human's
    action names in the task's order (default: the puzzle's, g, w, b); a recorded action
    outside them is an error, never a new action. Refused besides: a turn recorded twice
    (session, k), a duration above its limit (and grace) that is not a timeout, durations in
    milliseconds (most above the limit), a timeout on a turn whose action is not the pass
    (``wait`` or ``w``: what a turn left to the clock is). Without a ``legal`` column every turn
    is taken to allow every action: a warning (``TurnData.warnings``)."""
    source = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            header = reader.fieldnames or []
            rows = list(reader)
    except FileNotFoundError:
        raise FitError(f"{source}: no such CSV file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise FitError(f"{source}: cannot read the CSV file: {exc}") from None
    column = {}
    for key, names in CSV_COLUMNS.items():
        found = next((n for n in names if n in header), None)
        if found is not None:
            column[key] = found
    for required in ("participant", "action"):
        if required not in column:
            raise FitError(f"{source}: expected a column {required!r} (or {', '.join(CSV_COLUMNS[required][1:])}); "
                           f"the header has {', '.join(header) or 'nothing'}")
    if not rows:
        raise FitError(f"{source}: no rows")
    actions = HUMAN_ACTIONS if actions is None else tuple(actions)
    if len(actions) < 2 or len(set(actions)) != len(actions):
        raise FitError(f"the human needs at least two distinct actions, got {actions!r}")
    timeout = timeout_action_of(actions)

    def cell(row: Mapping, key: str, line: int) -> str | None:
        name = column.get(key)
        value = None if name is None else (row.get(name) or "").strip()
        return value or None

    def number(text: str | None, key: str, line: int, integer: bool = False) -> float | int | None:
        if text is None:
            return None
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise FitError(f"{source}:{line}: column {column[key]!r} must be {'an integer' if integer else 'a number'}, "
                           f"got {text!r}") from None
        if not integer and not math.isfinite(value):
            raise FitError(f"{source}:{line}: column {column[key]!r} must be a finite number, got {text!r}")
        return value

    _check_units(source, rows, column)
    turns = []
    order: Counter = Counter()
    for line, row in enumerate(rows, start=2):
        participant = cell(row, "participant", line)
        action = cell(row, "action", line)
        if participant is None or action is None:
            raise FitError(f"{source}:{line}: participant and action must not be empty")
        if action not in actions:
            raise FitError(f"{source}:{line}: action {action!r} is not one of the task's actions {', '.join(actions)}")
        session = cell(row, "session", line) or participant
        order[session] += 1
        legal_text = cell(row, "legal", line)
        legal = actions if legal_text is None else tuple(a.strip() for a in legal_text.split("|") if a.strip())
        wrong = [a for a in legal if a not in actions]
        if wrong or action not in legal:
            raise FitError(f"{source}:{line}: legal {legal_text!r} must list actions among {', '.join(actions)}, "
                           f"including the one played ({action!r})")
        timed = cell(row, "timed_out", line)
        if timed not in (None, "0", "1", "true", "false", "True", "False"):
            raise FitError(f"{source}:{line}: timed_out must be 0 or 1, got {timed!r}")
        duration = number(cell(row, "duration_s", line), "duration_s", line)
        if duration is not None and duration < 0:
            raise FitError(f"{source}:{line}: duration_s must be >= 0 seconds, got {duration!r}")
        limit = number(cell(row, "limit_s", line), "limit_s", line)
        if limit is not None and limit <= 0:
            raise FitError(f"{source}:{line}: limit_s must be > 0 seconds, got {limit!r}")
        grace = number(cell(row, "grace_s", line), "grace_s", line) or 0.0
        if grace < 0:
            raise FitError(f"{source}:{line}: grace_s must be >= 0 seconds, got {grace!r}")
        timed_out = timed in ("1", "true", "True")
        if timed_out and action != timeout:
            raise FitError(f"{source}:{line}: a timeout (timed_out=1) is a turn left to the clock, recorded as the pass "
                           f"{timeout!r}; this one is {action!r}" if timeout else
                           f"{source}:{line}: a timeout (timed_out=1) needs a pass among the actions ({', '.join(actions)})")
        if not timed_out and duration is not None and limit is not None and duration > limit + grace:
            raise FitError(f"{source}:{line}: duration_s {duration:g} s is above limit_s {limit:g} s (+ {grace:g} s grace) and "
                           "the turn did not time out: a move that late is a timeout (timed_out=1), or give the grace within "
                           "which it still counts (grace_s)")
        k = number(cell(row, "k", line), "k", line, integer=True)
        position = number(cell(row, "position", line), "position", line, integer=True)
        turns.append(Turn(participant, session, int(position or 1), cell(row, "puzzle", line) or session,
                          cell(row, "kind", line) or "study", int(k if k is not None else order[session]), action, legal,
                          duration, timed_out, limit, grace))
    warnings = () if "legal" in column else (
        f"{source} has no column 'legal': every turn is taken to allow every action ({', '.join(actions)}), and one on "
        "which an action was impossible (an error on the puzzle's last empty slot) is counted as a free choice",)
    return TurnData(actions, tuple(turns), {"kind": "csv", "path": source}, {}, human, None, warnings)


def _check_units(source: str, rows: Sequence[Mapping], column: Mapping[str, str]) -> None:
    """Durations in seconds, checked against the turn limit: a file whose durations are mostly
    above their limit records milliseconds (or something else), not seconds."""
    if "duration_s" not in column or "limit_s" not in column:
        return
    pairs = []
    for row in rows:
        try:
            pairs.append((float(row[column["duration_s"]]), float(row[column["limit_s"]])))
        except (TypeError, ValueError):
            continue  # an empty or bad cell: the row's own check says so
    over = [d for d, L in pairs if d > L]
    if pairs and len(over) > len(pairs) / 2:
        median = float(np.median([d for d, _ in pairs]))
        raise FitError(f"{source}: {len(over)} of {len(pairs)} durations are above their turn limit (median {median:g} "
                       f"against a limit of {pairs[0][1]:g} s): duration_s must be in seconds; are these milliseconds?")


# -- the fit -------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class StudyFit:
    """Everything ``hrcopt study fit`` finds (see the module docstring)."""

    data: TurnData
    posterior: PopulationPosterior
    participant_ids: tuple[str, ...]
    counts: np.ndarray
    participant_mean: np.ndarray
    participant_interval: np.ndarray
    durations: Mapping[str, LognormalFit]
    durations_skipped: Mapping[str, str]
    learning: tuple[LearningTest, ...]
    checks: tuple[PredictiveCheck, ...]
    level: float
    seed: int
    excluded_turns: int
    timeouts: int
    warnings: tuple[str, ...] = ()

    @property
    def actions(self) -> tuple[str, ...]:
        return self.data.actions

    @property
    def model(self) -> PopulationModel:
        participants = tuple(ParticipantPosterior(pid, tuple(int(c) for c in self.counts[i]),
                                                  tuple(float(x) for x in self.participant_mean[i]),
                                                  tuple(float(x) for x in self.participant_interval[0, i]),
                                                  tuple(float(x) for x in self.participant_interval[1, i]))
                             for i, pid in enumerate(self.participant_ids))
        durations = {a: f.distribution for a, f in self.durations.items()}
        return PopulationModel(self.actions, self.posterior.draws, durations, participants, self.data.human, self.data.task,
                               dict(self.data.study), self.source, self.level)

    @property
    def source(self) -> dict[str, Any]:
        turns = self.data.turns
        return {**self.data.source, "participants": len(self.participant_ids), "sessions": len({t.session for t in turns}),
                "turns": len(turns), "turns_counted": int(self.counts.sum()), "turns_without_every_action": self.excluded_turns,
                "timeouts": self.timeouts}

    def population_rows(self) -> list[dict[str, Any]]:
        """The population's mean probabilities (with intervals) and the spread of a new
        participant, per action; and its concentration."""
        post = self.posterior
        mean_iv = post.interval(post.mean_draws, self.level)
        new_mean, new_iv = post.new_participant(self.level)
        return [{"action": a, "mean": float(post.mean_probabilities[k]), "mean_lower": float(mean_iv[0, k]),
                 "mean_upper": float(mean_iv[1, k]), "new_participant_lower": float(new_iv[0, k]),
                 "new_participant_upper": float(new_iv[1, k])} for k, a in enumerate(self.actions)]

    def concentration(self) -> dict[str, float]:
        post = self.posterior
        iv = post.interval(post.concentration_draws, self.level)
        return {"mean": float(post.concentration_draws.mean()), "median": float(np.median(post.concentration_draws)),
                "lower": float(iv[0]), "upper": float(iv[1]), "mode": float(post.mode.sum())}

    def participant_rows(self) -> list[dict[str, Any]]:
        rows = []
        by = Counter(t.participant for t in self.data.turns)
        for i, pid in enumerate(self.participant_ids):
            row: dict[str, Any] = {"participant": pid, "turns": by[pid], "turns_counted": int(self.counts[i].sum())}
            for k, a in enumerate(self.actions):
                row[f"n_{a}"] = int(self.counts[i, k])
            for k, a in enumerate(self.actions):
                row[f"p_{a}"] = float(self.participant_mean[i, k])
                row[f"p_{a}_lower"] = float(self.participant_interval[0, i, k])
                row[f"p_{a}_upper"] = float(self.participant_interval[1, i, k])
            rows.append(row)
        return rows

    def document(self) -> dict[str, Any]:
        """The model file's JSON: the population (with its posterior draws), the participants,
        the durations and the fit's checks."""
        doc = population_document(self.model)
        post = self.posterior
        doc["population"].update({
            "method": post.method, "importance_draws": post.proposal_draws, "effective_sample_size": post.ess,
            "hyperprior": {"mean": "Dirichlet(1, ..., 1)", "concentration": "p(A) = 1 / (1 + A)^2"},
            "alpha_mode": [float(a) for a in post.mode], "rows": self.population_rows(), "concentration": self.concentration(),
        })
        doc["durations"] = {a: f.document() for a, f in self.durations.items()}
        doc["durations_skipped"] = dict(self.durations_skipped)
        doc["learning"] = [t.document() for t in self.learning]
        doc["posterior_predictive"] = [c.document() for c in self.checks]
        doc["warnings"] = list(self.warnings)
        doc["seed"] = self.seed
        return doc

    def summary(self) -> dict[str, Any]:
        """The document without the draws (what ``--json`` prints)."""
        doc = self.document()
        doc["population"] = {k: v for k, v in doc["population"].items() if k != "alpha_draws"}
        return doc


def _check_seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise FitError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def fit_stages(actions: Sequence[str]) -> tuple[str, ...]:
    """The stages of :func:`fit_study`, in order: the population's posterior, the duration of
    each action, the learning tests, the posterior-predictive checks."""
    return ("population", *(f"duration of {a}" for a in actions), "learning", "checks")


def fit_study(data: TurnData, level: float = DEFAULT_LEVEL, seed: int = 1, bootstrap: int = 200, permutations: int = 5000,
              replications: int = 1000, learning_action: str | None = None,
              advance: Callable[[str], None] | None = None) -> StudyFit:
    """Fit the human model of ``data`` (see the module docstring). Every random draw comes
    from ``seed`` (one independent stream per part of the fit); ``bootstrap``,
    ``permutations`` and ``replications`` size the duration check, the learning test and the
    posterior-predictive checks; ``learning_action`` is the action whose probability the
    learning test follows (default: the first, g = I1). ``advance`` is called with the name of
    each stage of :func:`fit_stages` as it ends (a progress bar)."""
    done = advance or (lambda _stage: None)
    seed = _check_seed(seed)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
    actions = data.actions
    index = {a: k for k, a in enumerate(actions)}
    ids = tuple(data.participants)
    row = {p: i for i, p in enumerate(ids)}
    counts = np.zeros((len(ids), len(actions)), dtype=np.int64)
    kept = [t for t in data.turns if data.full_choice(t)]
    for t in kept:
        counts[row[t.participant], index[t.action]] += 1
    posterior = fit_population(counts, actions, streams[0])
    mean, interval = posterior.participants(counts, level)
    done("population")
    # durations: moves played in time, > 0 s
    durations, skipped = {}, {}
    for a in actions:
        moves = [t for t in data.turns if t.action == a and not t.timed_out and t.duration_s is not None and t.duration_s > 0]
        if len(moves) < 3 or sum(1 for t in moves if t.limit_s is None or t.duration_s < t.limit_s) < 2:
            skipped[a] = f"{len(moves)} timed durations (a lognormal needs at least 3, 2 below the turn limit)"
        else:
            grace = max(t.grace_s for t in moves)
            durations[a] = fit_lognormal(a, [t.duration_s for t in moves], [t.limit_s for t in moves], grace, level,
                                         streams[1], bootstrap)
        done(f"duration of {a}")
    # learning: the retained turns, against the turn index and the puzzle order
    action = actions[0] if learning_action is None else learning_action
    if action not in index:
        raise FitError(f"learning action {action!r} is not one of {', '.join(actions)}")
    groups = [row[t.participant] for t in kept]
    hits = [int(t.action == action) for t in kept]
    tests = (learning_test(groups, hits, [t.k for t in kept], action, "turn", streams[2], permutations),
             learning_test(groups, hits, [t.position for t in kept], action, "puzzle", streams[2], permutations))
    done("learning")
    sequences: list[list[np.ndarray]] = [[] for _ in ids]
    by_session: dict[str, list[Turn]] = {}
    for t in kept:
        by_session.setdefault(t.session, []).append(t)
    for s, ts in by_session.items():
        ts = sorted(ts, key=lambda t: t.k)
        sequences[row[ts[0].participant]].append(np.array([index[t.action] for t in ts]))
    checks = tuple(posterior_predictive(posterior, counts, sequences, streams[3], replications, level))
    done("checks")
    warnings = list(data.warnings)
    if len(ids) == 1:
        warnings.append(f"one participant ({ids[0]}): the population's spread between participants is its prior's, "
                        "not measured")
    warnings += [f"duration of {a}: {w}" for a, f in durations.items() for w in f.warnings]
    warnings += [f"learning: P({t.action}) against the {t.against}: {t.verdict}" for t in tests if t.p_value is None]
    return StudyFit(data, posterior, ids, counts, mean, interval, durations, skipped, tests, checks, float(level), seed,
                    len(data.turns) - len(kept), sum(1 for t in data.turns if t.timed_out), tuple(warnings))

