"""The array form of a task (:mod:`hrcopt.methods.tabular`): the humans' chance probabilities."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.errors import InvalidGameError
from hrcopt.methods.tabular import tabulate
from hrcopt.tasks.assembly import AssemblyTask, Durations, HumanModel
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS


@pytest.mark.parametrize("last_slot_errors", [True, False])
def test_iid_probabilities_are_each_models_chance_probabilities(last_slot_errors):
    """Many i.i.d. humans at once equal chance_probabilities of each one's behaviour; on the real
    puzzle's last empty slot (g, w legal only) the model's I1, I2 renormalised to sum to 1."""
    table = tabulate(AssemblyTask(Durations.from_ratio(3), 3, last_slot_errors=last_slot_errors))
    models = [HumanModel(0.6, 0.2), HumanModel(0.1, 0.3), HumanModel(0.5, 0.5)]
    p = table.iid_probabilities([[m.probabilities[a] for a in HUMAN_ACTIONS] for m in models], HUMAN_ACTIONS)
    for pk, m in zip(p, models):
        np.testing.assert_array_equal(pk, table.chance_probabilities(m.action_probabilities))
    restricted = [n for n in table.chances if len(table.legal[n]) == 2]
    assert bool(restricted) == (not last_slot_errors)
    for n in restricted:
        assert p[0, n, :2] == pytest.approx([0.6 / 0.8, 0.2 / 0.8], rel=1e-15)


def test_iid_probabilities_refuse_a_human_with_no_legal_action():
    table = tabulate(AssemblyTask(Durations.from_ratio(3), 2, last_slot_errors=False))
    with pytest.raises(InvalidGameError, match=r"human 1's probabilities \[0.0, 0.0, 1.0\] over g, w, b give none to the legal actions g, w"):
        table.iid_probabilities([[0.6, 0.2, 0.2], [0.0, 0.0, 1.0]], HUMAN_ACTIONS)
