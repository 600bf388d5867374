"""A study's protocol (Sec. 5.3.1): the puzzles each participant plays, in order, and the robot's
conditions (metric sets) they are played under. A protocol file (TOML) says it:

    [protocol]
    training = ["training-1", "training-2"]   # played first, in this order
    puzzles = ["puzzle-1", "puzzle-2", "puzzle-3", "puzzle-4", "puzzle-5"]
    drawn = 3                                 # drawn at random per participant among puzzles
    conditions = ["C2", "C1"]                 # the robot's metric sets

With one condition, the participant plays the training puzzles, then the drawn ones, under it
(the paper's study: C2). With several the study is within-subject: each participant plays the
drawn puzzles under each condition, the conditions' order counterbalanced between participants
(the k-th participant of the study starts with condition k mod n, and takes them in the file's
cyclic order), the training puzzles first under the participant's first condition. The paper's
participants played C2 only and C1 was deduced from their actions (Sec. 5.3.3); a simulated
study measures both. :data:`PAPER_PROTOCOL` is the bundled file of Sec. 5.3.1 (C2 and C1)."""

from __future__ import annotations

import random
from collections.abc import Collection, Mapping
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from hrcopt.errors import ScenarioError, UnknownNameError
from hrcopt.metrics import get_metric_set
from hrcopt.study.puzzles import read_toml

__all__ = ["PAPER_PROTOCOL", "StudyProtocol", "load_protocol"]

_KEYS = ("training", "puzzles", "drawn", "conditions")


@dataclass(frozen=True)
class StudyProtocol:
    """The puzzles of a protocol (``training`` first, then ``drawn`` of ``puzzles`` at random)
    and its ``conditions`` (registered metric-set names), see the module docstring."""

    training: tuple[str, ...]
    puzzles: tuple[str, ...]
    drawn: int
    conditions: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in ("training", "puzzles", "conditions"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(v, str) and v for v in value):
                raise ScenarioError(f"a protocol's {name} is a list of names, got {value!r}")
            object.__setattr__(self, name, tuple(value))
        if not self.puzzles:
            raise ScenarioError("a protocol needs at least one puzzle in puzzles")
        if isinstance(self.drawn, bool) or not isinstance(self.drawn, int) or not 1 <= self.drawn <= len(self.puzzles):
            raise ScenarioError(f"a protocol's drawn is the number of puzzles drawn among its {len(self.puzzles)}: an integer in "
                                f"1..{len(self.puzzles)}, got {self.drawn!r}")
        if len(set(self.puzzles)) != len(self.puzzles):
            raise ScenarioError(f"a protocol's puzzles are drawn without replacement: each once, got {list(self.puzzles)}")
        if not self.conditions or len(set(self.conditions)) != len(self.conditions):
            raise ScenarioError(f"a protocol's conditions are one or more distinct metric sets, got {list(self.conditions)}")
        object.__setattr__(self, "conditions", tuple(get_metric_set(c).name for c in self.conditions))

    @classmethod
    def from_dict(cls, document: Mapping, source: str = "protocol") -> StudyProtocol:
        """The protocol of a file's ``[protocol]`` table."""
        table = document.get("protocol")
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{source}: a protocol file has a [protocol] table")
        unknown = sorted(set(table) - set(_KEYS))
        missing = [k for k in _KEYS if k not in table]
        if unknown or missing:
            raise ScenarioError(f"{source}: [protocol] has the keys {', '.join(_KEYS)}; "
                                + (f"unknown: {', '.join(unknown)}" if unknown else f"missing: {', '.join(missing)}"))
        try:
            return cls(**{k: table[k] for k in _KEYS})
        except (ScenarioError, UnknownNameError) as exc:
            raise ScenarioError(f"{source}: {exc}") from None

    @property
    def sessions(self) -> int:
        """The sessions each participant plays."""
        return len(self.training) + self.drawn * len(self.conditions)

    def under(self, case: str) -> StudyProtocol:
        """This protocol's puzzles under the one condition ``case``."""
        return replace(self, conditions=(case,))

    def draw(self, available: Collection[str], seed: int | None = None) -> list[str]:
        """The puzzle ids a participant plays (each condition's): the training puzzles, then
        ``drawn`` of the puzzles at random (``seed``); each must be one of ``available``."""
        for p in (*self.training, *self.puzzles):
            if p not in available:
                raise UnknownNameError(f"the protocol's puzzle {p!r} is unknown; expected one of {', '.join(sorted(available))}")
        return [*self.training, *random.Random(seed).sample(list(self.puzzles), self.drawn)]

    def order(self, index: int) -> tuple[str, ...]:
        """The conditions, in the order the ``index``-th participant (from 0) plays them."""
        k = index % len(self.conditions)
        return self.conditions[k:] + self.conditions[:k]

    def plan(self, available: Collection[str], index: int, seed: int | None = None) -> list[tuple[str, str]]:
        """The ``index``-th participant's sessions, in order: (puzzle id, condition)."""
        chosen = self.draw(available, seed)
        training, study = chosen[:len(self.training)], chosen[len(self.training):]
        order = self.order(index)
        return [(p, order[0]) for p in training] + [(p, c) for c in order for p in study]


def load_protocol(path: str | Path) -> StudyProtocol:
    """The protocol of a protocol file (see the module docstring)."""
    return StudyProtocol.from_dict(read_toml(Path(path), "protocol file"), str(path))


#: Sec. 5.3.1: two training puzzles, then three of the five study puzzles, under C2 and C1
PAPER_PROTOCOL = load_protocol(Path(str(resources.files("hrcopt") / "data" / "protocols" / "paper.toml")))
