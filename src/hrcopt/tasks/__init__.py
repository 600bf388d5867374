"""Tasks, one package each, written in the paper's terms, and the registry of tasks by name.

A task follows the core task protocol (:mod:`hrcopt.core.task`). ``get_task(name, **parameters)``
makes one by name: the built-in ``assembly`` (Sec. 5, the puzzle of a human and a robot; its
parameters ``cubes``, ``correction``, ``last_slot_errors`` and the durations, as ``durations`` or as JSON-friendly
``human_times``/``robot_times``), ``assembly-team`` (two humans and a robot) and ``gutter``
(Sec. 3), and any task a user (or a scenario file) registers with :func:`register_task`. The service's ``POST /v1/decide``, the
PettingZoo environment and the command line name tasks this way.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from hrcopt.core.registry import Registry
from hrcopt.errors import HrcoptError, InvalidGameError

TaskFactory = Callable[..., Any]


def _durations(parameters: dict[str, Any]) -> dict[str, Any]:
    """JSON-friendly parameters of the assembly tasks: ``human_times`` and ``robot_times``
    (g, w, b and g, w, c in seconds) stand for ``durations``."""
    from hrcopt.tasks.assembly import Durations

    out = dict(parameters)
    if "human_times" in out or "robot_times" in out:
        if "durations" in out:
            raise InvalidGameError("give either durations or human_times/robot_times, not both")
        base = Durations()
        out["durations"] = Durations(tuple(out.pop("human_times", base.human)), tuple(out.pop("robot_times", base.robot)))
    return out


def _assembly(**parameters: Any) -> Any:
    from hrcopt.tasks.assembly import AssemblyTask

    return AssemblyTask(**_durations(parameters))


def _assembly_team(**parameters: Any) -> Any:
    from hrcopt.tasks.assembly import AssemblyTeamTask

    return AssemblyTeamTask(**_durations(parameters))


def _gutter(**parameters: Any) -> Any:
    from hrcopt.tasks.gutter import GutterTask

    return GutterTask(**parameters)


TASKS: Registry[TaskFactory] = Registry("task", entries={"assembly": _assembly, "assembly-team": _assembly_team,
                                                      "gutter": _gutter})


def register_task(name: str, factory: TaskFactory, replace: bool = False) -> None:
    """Make a task available by ``name``: ``factory(**parameters)`` returns the task (the
    registry's one rule: a name already taken needs ``replace=True``)."""
    TASKS.register(factory, name, replace)


def task_names() -> tuple[str, ...]:
    return tuple(TASKS)


def get_task(name: str, **parameters: Any) -> Any:
    """The task called ``name``, made with ``parameters`` (UnknownNameError lists the names; a
    parameter the task does not take is an InvalidGameError naming it)."""
    factory = TASKS[name]
    try:
        return factory(**parameters)
    except HrcoptError:
        raise
    except TypeError as exc:
        unknown = re.search(r"unexpected keyword argument '([^']*)'", str(exc))
        if unknown:
            raise InvalidGameError(f"task {name!r} has no parameter {unknown.group(1)!r}") from None
        reason = re.sub(r"^[\w.<>]+\(\) ", "", str(exc))  # the reason without the function's Python name
        raise InvalidGameError(f"task {name!r}: its parameters {', '.join(sorted(parameters)) or '(none)'} do not make a task: "
                               f"{reason}") from None


__all__ = ["TASKS", "get_task", "register_task", "task_names"]
