"""The iteration k of Sec. 3: an iteration derived for new durations is the one built anew."""

from __future__ import annotations

import pytest

from dataclasses import dataclass

from hrcopt.core import Action, Agent, Iteration, UtilityFunction
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import HrcoptError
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
    derived = template.with_durations(((7.5, 0.0, 7.5), (31.25, 0.0, 31.25)), 38.75)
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


def test_an_iteration_with_new_durations_keeps_its_agents_actions_and_descriptions():
    template = Iteration(agents(20, 60), Progress(), 80.0)
    derived = template.with_durations(((7.5, 0.0, 7.5), (31.25, 0.0, 31.25)), 38.75)
    assert [a.action("g").units for a in derived.agents] == [1.0, 1.0] and derived.agents[1].action("c").duration == 31.25


@pytest.mark.parametrize(("durations", "message"), [
    (((1.0, 0.0, 1.0),), "durations of each of the 2 agents"),
    (((1.0, 0.0), (1.0, 0.0, 1.0)), "agent 'human' has 3 actions; got 2 durations"),
    (((1.0, 0.0, -3.0), (1.0, 0.0, 1.0)), "duration of action 'b' must be 0 or between .* got -3.0"),
])
def test_new_durations_must_fit_the_agents_actions(durations, message):
    template = Iteration(agents(20, 60), Progress(), 80.0)
    with pytest.raises(HrcoptError, match=message):
        template.with_durations(durations, 2.0)


def test_copies_share_the_structure_and_key_made_once_in_their_iteration():
    """An iteration's structure and key are made when first asked; its copies in another state
    (and with other quantities: the same structure) take the ones it makes, equal to those of an
    iteration built anew; an agent made for new durations hashes when first asked, as one
    built with them."""
    template = Iteration(agents(20, 60), Progress(), 80.0)
    derived = template.with_durations(((7.5, 0.0, 7.5), (31.25, 0.0, 31.25)), 38.75)
    here, there, quantified = derived.with_state("here"), derived.with_state("there"), derived.with_quantities({"t_C1": 1.0})
    assert here.structure is there.structure is quantified.structure is derived.structure
    built = Iteration(agents(7.5, 31.25), Progress(), 38.75)
    assert here == there == built and hash(here) == hash(there) == hash(built) and quantified != built
    assert here.structure == built.structure and hash(derived.agents[0]) == hash(agents(7.5, 31.25)[0])
    assert derived.with_durations(((20.0, 0.0, 20.0), (60.0, 0.0, 60.0)), 80.0) == template


def test_an_iteration_for_new_durations_makes_its_agents_when_first_read():
    """Derived again before its agents are read, moved to another state, pickled, or given fewer
    actions, an iteration for new durations is the iteration built anew; :attr:`durations` is
    every agent's, in order."""
    import pickle

    template = Iteration(agents(20, 60), Progress(), 80.0)
    derived = template.with_durations(((7.5, 0.0, 7.5), (31.25, 0.0, 31.25)), 38.75)
    assert "agents" not in derived.__dict__ and derived.durations == ((7.5, 0.0, 7.5), (31.25, 0.0, 31.25))
    again = derived.with_durations(((12.0, 0.0, 12.0), (3.0, 0.0, 3.0)), 15.0)
    assert again == Iteration(agents(12, 3), Progress(), 15.0) and again.agents[1].durations == (3.0, 0.0, 3.0)
    moved = derived.with_state("here")
    assert pickle.loads(pickle.dumps(moved)) == moved == Iteration(agents(7.5, 31.25), Progress(), 38.75)
    fewer = derived.with_actions({"robot": ("w", "g")})
    assert fewer.agents[1].action_names == ("w", "g") and fewer.durations == ((7.5, 0.0, 7.5), (0.0, 31.25))
    assert template.durations == ((20.0, 0.0, 20.0), (60.0, 0.0, 60.0))


def test_durations_of_any_number_type_or_sequence_give_the_iteration_built_for_them():
    """Lists and integer seconds (:meth:`Agent.checked_durations` reads them): the same
    iteration as float tuples, and a value off the range names its action."""
    template = Iteration(agents(20, 60), Progress(), 80.0)
    built = Iteration(agents(7, 31), Progress(), 38.0)
    assert template.with_durations([[7, 0, 7], (31.0, 0.0, 31.0)], 38.0) == built
    assert template.with_durations(((7, 0, 7), (31, 0, 31)), 38).durations == ((7.0, 0.0, 7.0), (31.0, 0.0, 31.0))
    with pytest.raises(HrcoptError, match="duration of action 'g' must be 0 or between"):
        template.with_durations(((float("nan"), 0.0, 7.0), (31.0, 0.0, 31.0)), 38.0)


def test_a_copy_with_other_actions_derives_iterations_for_new_durations_of_its_own_actions():
    """What an iteration keeps for :meth:`Iteration.with_durations` is its own: a copy with
    fewer actions (or other quantities) derives from its agents and keeps its quantities."""
    template = Iteration(agents(20, 60), Progress(), 80.0)
    template.with_durations(((7.5, 0.0, 7.5), (31.25, 0.0, 31.25)), 38.75)  # the template's made once here
    fewer = template.with_actions({"robot": ("w", "g")})
    derived = fewer.with_durations(((1.0, 0.0, 1.0), (0.0, 2.0)), 3.0)
    assert derived.agents[1].action_names == ("w", "g") and derived.durations == ((1.0, 0.0, 1.0), (0.0, 2.0))
    with pytest.raises(HrcoptError, match="agent 'robot' has 2 actions; got 3 durations"):
        fewer.with_durations(((1.0, 0.0, 1.0), (0.0, 2.0, 2.0)), 3.0)
    quantified = template.with_quantities({"t_C1": 4.0}).with_durations(((7.5, 0.0, 7.5), (31.25, 0.0, 31.25)), 38.75)
    assert quantified.quantities == {"t_C1": 4.0} and quantified == Iteration(agents(7.5, 31.25), Progress(), 38.75).with_quantities({"t_C1": 4.0})
