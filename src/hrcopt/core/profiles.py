"""Action profiles (Eq. 5) and utility profiles (Eq. 7).

An :class:`ActionProfile` ``(A)^k = (A_1^k, ..., A_n^k)`` groups the action chosen by each
agent at iteration *k*. A :class:`UtilityProfile` ``(U)_A^k`` holds, for every action profile
of the iteration, the utility of each agent: it is what the utility function f_u (Eq. 7)
produces and what the decision function d_{M,S} (Eq. 6) consumes.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from hrcopt.errors import InvalidGameError


@dataclass(frozen=True, slots=True)
class ActionProfile:
    """``(A)^k`` of Eq. 5: one action name per agent, in the agents' order. Slotted: a table of
    profiles makes one per leaf, and every rule reads its ``actions``."""

    agents: tuple[str, ...]
    actions: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.agents) != len(self.actions):
            raise InvalidGameError(f"profile has {len(self.agents)} agents but {len(self.actions)} actions")

    @classmethod
    def of(cls, agents: tuple[str, ...], actions: tuple[str, ...]) -> ActionProfile:
        """The profile of ``actions`` (one per agent, in order: the caller's guarantee, as
        ``itertools.product`` over the agents' actions gives them), without the check."""
        profile = _new(cls)
        _set_agents(profile, agents)
        _set_actions(profile, actions)
        return profile

    def __getitem__(self, agent: str) -> str:
        try:
            return self.actions[self.agents.index(agent)]
        except ValueError:
            raise InvalidGameError(f"no agent {agent!r} in profile; agents are {self.agents}") from None

    def as_dict(self) -> dict[str, str]:
        return dict(zip(self.agents, self.actions))

    def __str__(self) -> str:
        return "(" + ", ".join(f"{g}:{a}" for g, a in zip(self.agents, self.actions)) + ")"


_new = object.__new__
_set_agents = ActionProfile.agents.__set__  # type: ignore[misc, attr-defined] # the slots' own setters (the frozen class refuses setattr)
_set_actions = ActionProfile.actions.__set__  # type: ignore[misc, attr-defined]


@dataclass(frozen=True)
class UtilityProfile:
    """``(U)_A^k`` of Eq. 7: for each action profile (a tuple of action names in agent
    order), the tuple of the agents' utilities ``(U_{A_1}, ..., U_{A_n})``."""

    agents: tuple[str, ...]
    action_sets: tuple[tuple[str, ...], ...]
    table: Mapping[tuple[str, ...], tuple[float, ...]]

    def __post_init__(self) -> None:
        for actions in itertools.product(*self.action_sets):
            if actions not in self.table:
                raise InvalidGameError(f"utility profile lacks the action profile {actions}")

    def __getitem__(self, actions: tuple[str, ...]) -> tuple[float, ...]:
        return self.table[tuple(actions)]

    def utility(self, agent: str, actions: tuple[str, ...]) -> float:
        """``U_{A_i}`` of agent ``agent`` for the action profile ``actions``."""
        return self.table[tuple(actions)][self.agents.index(agent)]

    def profiles(self) -> Iterator[tuple[str, ...]]:
        return iter(itertools.product(*self.action_sets))
