"""The registry of tasks by name: the built-in ones, a user's own, and clear errors."""

from __future__ import annotations

import pytest

from hrcopt.core import Task
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.tasks import TASKS, get_task, register_task
from hrcopt.tasks.assembly import AssemblyTask, AssemblyTeamTask, Durations


def test_the_built_in_tasks_follow_the_protocol():
    assert isinstance(get_task("assembly"), AssemblyTask)
    assert get_task("assembly", cubes=2, durations=Durations.from_ratio(3)).cubes == 2
    assert isinstance(get_task("assembly-team"), AssemblyTeamTask)
    for name in ("assembly", "assembly-team", "gutter"):
        task = get_task(name)
        assert isinstance(task, Task)
        assert not task.initial_state().complete


def test_a_users_task_is_registered_by_name():
    register_task("tiny-puzzle", lambda **kw: AssemblyTask(cubes=1, **kw))
    try:
        assert get_task("tiny-puzzle").cubes == 1
        with pytest.raises(InvalidGameError, match="already registered"):
            register_task("tiny-puzzle", lambda: None)
    finally:
        TASKS.unregister("tiny-puzzle")


def test_bad_names_and_parameters():
    with pytest.raises(UnknownNameError, match="unknown task 'puzle'; expected one of assembly"):
        get_task("puzle")
    with pytest.raises(InvalidGameError, match="task 'assembly' has no parameter 'colour'$"):
        get_task("assembly", colour="red")
