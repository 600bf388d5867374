"""The assembly task's durations (Sec. 5.4.3: t_h = {15, 0, 15}, t_r = {15k, 0, 15k}) as
:class:`~hrcopt.tasks.assembly.rules.Durations` reads them."""

from __future__ import annotations

import pytest

from hrcopt.errors import InvalidDurationError
from hrcopt.tasks.assembly import Durations


def test_durations_read_three_numbers_one_number_or_a_string_alike():
    """Figure 4's durations (t_h = 20 s, t_r = 60 s, a wait 0 s) in each form are one value."""
    figure4 = Durations((20.0, 0.0, 20.0), (60.0, 0.0, 60.0))
    for human, robot in (((20, 0, 20), (60, 0, 60)), (20, 60), ("20,0,20", "60, 0, 60"), ([20, 0, 20], [60.0, 0, 60])):
        made = Durations(human, robot)
        assert made == figure4 and hash(made) == hash(figure4) and made.human == (20.0, 0.0, 20.0)
    assert Durations.from_ratio(3) == Durations(15, 45)


@pytest.mark.parametrize(("human", "message"), [
    ((20, 0), "human time must be one number or three"),
    ((20, 0, -1), "human time of 'b'"),
    ((0, 0, 20), "human time of 'g' must be > 0 s"),
    ("fast", "human time"),
])
def test_durations_off_the_model_are_refused_naming_the_value(human, message):
    with pytest.raises(InvalidDurationError, match=message):
        Durations(human, (60, 0, 60))
