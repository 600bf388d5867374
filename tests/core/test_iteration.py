"""The iteration k of Sec. 3: an iteration derived for new durations is the one built anew."""

from __future__ import annotations

import pytest

from dataclasses import dataclass

from hrcopt.core import Action, Agent, Iteration, UtilityFunction
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidGameError
from hrcopt.metrics import C2


@dataclass(frozen=True)
class Progress:
    """G of Table 2 where no error was made: a good action 1, a wait 0, an error or a correction -1."""

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return {"g": 1.0, "w": 0.0}.get(profile.actions[agent], -1.0)


def agents(th: float, tr: float) -> tuple[Agent, Agent]:
    human = Agent("human", "human", (Action("g", th, units=1.0), Action("w", 0.0), Action("b", th)))
    robot = Agent("robot", "robot", (Action("g", tr, units=1.0), Action("w", 0.0), Action("c", tr)))
    return human, robot


def test_an_iteration_with_new_agents_is_the_iteration_built_for_them():
    template = Iteration(agents(20, 60), Progress(), 80.0)
    derived = template.with_agents(agents(7.5, 31.25), 38.75)
    built = Iteration(agents(7.5, 31.25), Progress(), 38.75)
    assert derived == built and hash(derived) == hash(built) and derived != template
    assert derived.structure == built.structure and derived.shape == built.shape and derived.iteration_time == 38.75
    # Figure 4's utilities for these durations (Eq. 12, 13): the human's g is worth t / t_h = 38.75 / 7.5
    f = UtilityFunction()
    assert f.utility_table(derived, C2) == f.utility_table(built, C2)
    assert f.utility_table(derived, C2)[0] == (38.75 / 7.5, -38.75 / 31.25)


def test_an_agent_made_for_new_durations_hashes_as_one_built_with_them():
    made = agents(20, 60)[1].with_durations((12.0, 0.0, 12.0))
    assert made == agents(20, 12)[1] and hash(made) == hash(agents(20, 12)[1])


@pytest.mark.parametrize("other", [
    (Agent("person", "human", (Action("g", 1.0), Action("w", 0.0), Action("b", 1.0))), agents(1, 1)[1]),
    (Agent("human", "human", (Action("g", 1.0), Action("b", 1.0))), agents(1, 1)[1]),
    agents(1, 1)[:1],
])
def test_new_agents_must_keep_the_names_and_actions(other):
    template = Iteration(agents(20, 60), Progress(), 80.0)
    with pytest.raises(InvalidGameError, match="keeps the agents' names, kinds and actions"):
        template.with_agents(other, 2.0)
