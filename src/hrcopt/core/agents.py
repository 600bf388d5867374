"""Agents and their actions (Sec. 3 of the paper, Eq. 2-4).

An :class:`Agent` (a human or a robot) can carry out a finite set of :class:`Action`; each
action has a duration ``t_{A_{i,a}}``. The set of feasible actions of agent *i* at
iteration *k*, ``{A_i}^k`` (Eq. 4), is the agent's ``actions`` tuple, in a fixed order that
every strategy uses to break ties.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from hrcopt.errors import InvalidDurationError, InvalidGameError, UnknownActionError

AgentKind = Literal["human", "robot"]


#: the shortest duration of an action that takes time: Eq. 12's time metric divides by it, and
#: below a millisecond its utility is no longer a number a decision can be made on (5e-324 s: inf)
MIN_DURATION_S = 1e-3
#: the longest duration: sums of durations over a game's iterations stay finite
MAX_DURATION_S = 1e6


def check_duration(value: object, what: str) -> float:
    """Return ``value`` as a float duration in seconds: 0 (an action that takes no time) or in
    [:data:`MIN_DURATION_S`, :data:`MAX_DURATION_S`], what the utilities of Eq. 12 can be
    computed with; else raise InvalidDurationError."""
    seconds = duration_or_none(value)
    if seconds is not None:
        return seconds
    try:
        float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidDurationError(f"{what} must be a number of seconds, got {value!r}") from None
    except OverflowError:  # a number, too large for a float
        pass
    raise InvalidDurationError(f"{what} must be 0 or between {MIN_DURATION_S:g} and {MAX_DURATION_S:g} s, got {value!r}")


def durations_or_none(values: Sequence[object]) -> tuple[float, ...] | None:
    """``values`` as float durations in seconds when :func:`check_duration` accepts every one,
    else None: the rule of a duration, written once (0, or within [:data:`MIN_DURATION_S`,
    :data:`MAX_DURATION_S`]), checked without a call per value (an agent's durations, a task's
    new ones); the message of the first bad one is made by :func:`check_duration`."""
    seconds = values
    for t in values:
        if type(t) is not float:  # ints, numpy numbers, strings: all converted, once
            try:
                seconds = tuple(map(float, values))  # type: ignore[arg-type]
            except (TypeError, ValueError, OverflowError):
                return None
            break
    for t in seconds:
        if not (t == 0 or MIN_DURATION_S <= t <= MAX_DURATION_S):  # type: ignore[operator] # NaN fails both
            return None
    return seconds if type(seconds) is tuple else tuple(seconds)  # type: ignore[arg-type]


def duration_or_none(value: object) -> float | None:
    """``value`` as a float duration in seconds when :func:`check_duration` accepts it, else None
    (:func:`durations_or_none` of the one value)."""
    seconds = durations_or_none((value,))
    return None if seconds is None else seconds[0]


@dataclass(frozen=True)
class Action:
    """One action ``A_{i,a}`` with its duration ``t_{A_{i,a}}`` in seconds and the task units
    it completes, N_c of Eq. 15 (a cube correctly placed: 1; a wait or an error: 0)."""

    name: str
    duration: float = 0.0
    description: str = ""
    units: float = 0.0

    def __post_init__(self) -> None:
        d = self.__dict__  # a frozen dataclass's own attributes, set once here
        name, given, units = d["name"], d["duration"], d["units"]
        if not isinstance(name, str) or not name:
            raise InvalidGameError(f"an action name must be a non-empty string, got {name!r}")
        seconds = duration_or_none(given)  # the check without its message, made only for a duration it refuses
        d["duration"] = seconds if seconds is not None else check_duration(given, f"duration of action {name!r}")
        if isinstance(units, bool) or not isinstance(units, (int, float)) or not 0 <= units < math.inf:  # NaN fails too
            raise InvalidGameError(f"units of action {name!r} must be a finite number >= 0 (N_c of Eq. 15), got {units!r}")
        d["units"] = units if type(units) is float else float(units)


@dataclass(frozen=True)
class Agent:
    """An agent *i* of {N}: a name, its kind (human or robot) and its feasible actions {A_i} (Eq. 4)."""

    name: str
    kind: AgentKind
    actions: tuple[Action, ...] = field(default=())

    def __post_init__(self) -> None:
        d = self.__dict__  # a frozen dataclass's own attributes, set once here
        if self.kind not in ("human", "robot"):
            raise InvalidGameError(f"agent {self.name!r}: kind must be 'human' or 'robot', got {self.kind!r}")
        actions = d["actions"] = tuple(d["actions"])
        if not actions:
            raise InvalidGameError(f"agent {self.name!r} has no feasible action; expected at least one")
        names = tuple([a.name for a in actions])
        if len(set(names)) != len(names):
            raise InvalidGameError(f"agent {self.name!r} has duplicate action names {list(names)}")
        durations = tuple([a.duration for a in actions])
        d["_names"] = names
        d["_by_name"] = dict(zip(names, actions))
        d["_positions"] = {a: k for k, a in enumerate(names)}
        d["_durations"] = durations
        d["_hash"] = hash((self.name, self.kind, names, durations))

    def __getattr__(self, name: str) -> Any:
        """The actions of an agent made by :meth:`with_durations`, made when first read (a
        decision reads the durations only: :attr:`durations`, :meth:`duration_of`), and its
        hash, made when first hashed."""
        d = self.__dict__
        if name == "_hash" and "_durations" in d:  # of an agent made by with_durations: when first hashed
            found = d["_hash"] = hash((d["name"], d["kind"], d["_names"], d["_durations"]))
            return found
        if name in ("actions", "_by_name") and "_source" in d:
            moved = []
            for action, seconds in zip(d["_source"], d["_durations"]):
                if seconds == action.duration:
                    moved.append(action)
                    continue
                copy = object.__new__(Action)
                attributes = copy.__dict__
                attributes.update(action.__dict__)
                attributes["duration"] = seconds
                moved.append(copy)
            d["_by_name"] = dict(zip(d["_names"], moved))
            d["actions"] = tuple(moved)
            return d[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __hash__(self) -> int:  # computed once: an iteration's agents key its caches
        """Of the name, the kind and the actions' names and durations (equal agents have equal
        ones; the actions' own hashes are not computed: a task's agents for new durations are
        made at every call, :meth:`with_durations`, and hashed when first asked)."""
        return self._hash  # type: ignore[attr-defined]

    @property
    def action_names(self) -> tuple[str, ...]:
        return self._names  # type: ignore[attr-defined]

    def action(self, name: str) -> Action:
        """The action called ``name``; UnknownActionError names the allowed ones otherwise."""
        found = self._by_name.get(name)  # type: ignore[attr-defined]
        if found is not None:
            return found
        raise UnknownActionError(
            f"unknown action {name!r} for {self.kind} {self.name!r}; expected one of {', '.join(self.action_names)}"
        )

    @property
    def durations(self) -> tuple[float, ...]:
        """t_{A_{i,a}} of each action, in the order of :attr:`actions`."""
        return self._durations  # type: ignore[attr-defined]

    def duration_of(self, name: str) -> float:
        """t_{A_{i,a}} of the action called ``name`` (UnknownActionError as :meth:`action`)."""
        k = self._positions.get(name)  # type: ignore[attr-defined]
        return self._durations[k] if k is not None else self.action(name).duration  # type: ignore[attr-defined]

    def checked_durations(self, durations: tuple[float, ...]) -> tuple[float, ...]:
        """``durations``, one per action in order, as float seconds checked as
        :func:`check_duration` checks them (InvalidDurationError naming the action otherwise)."""
        names = self._names  # type: ignore[attr-defined]
        if len(durations) != len(names):
            raise InvalidDurationError(f"agent {self.name!r} has {len(names)} actions; got {len(durations)} durations")
        seconds = durations_or_none(durations)
        if seconds is None:
            for name, value in zip(names, durations):
                check_duration(value, f"duration of action {name!r}")  # raises for the first refused
        return seconds  # type: ignore[return-value]

    def with_durations(self, durations: tuple[float, ...]) -> Agent:
        """The same agent with the duration of each of its actions, in order, replaced by
        ``durations`` (checked as :func:`check_duration` checks them; names, kind, descriptions
        and units are this agent's, not checked again): a task's agents for new durations.
        Its :class:`Action` objects are made when first read."""
        seconds = self.checked_durations(durations)
        agent = object.__new__(Agent)
        attributes = agent.__dict__
        mine = self.__dict__
        attributes.update(mine)
        attributes.pop("actions", None)
        attributes.pop("_by_name", None)
        attributes.pop("_hash", None)  # made when first hashed (__getattr__)
        attributes["_source"] = mine["_source"] if "_source" in mine else mine["actions"]
        attributes["_durations"] = seconds
        return agent

    def index(self, name: str) -> int:
        """Position of action ``name`` in {A_i}."""
        return self.action_names.index(self.action(name).name)


# The field's default stays __init__'s (it is read when the class is made); without the class
# attribute, an agent of with_durations that has not made its actions yet reaches __getattr__.
del Agent.actions
