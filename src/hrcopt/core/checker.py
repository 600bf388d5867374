"""A checker for a user's own task (in the spirit of Gymnasium's env checker): it evaluates the
constraint {G}, every reward rule {R} and the utility f_u (Eq. 7) on every action profile of an
iteration and says exactly what is wrong, before a decision ever depends on it."""

from __future__ import annotations

import itertools
import math

from hrcopt.core.iteration import Iteration
from hrcopt.core.profiles import ActionProfile
from hrcopt.core.utility import MetricSet, UtilityFunction
from hrcopt.errors import HrcoptError, InvalidGameError


def iteration_problems(iteration: Iteration, metrics: MetricSet | None = None,
                       utility: UtilityFunction | None = None) -> list[str]:
    """Every problem found, one sentence each (empty when the iteration is sound):
    G outside {-1, 0, 1} (Table 2's scale), a non-finite reward or utility, an exception
    raised by a user's rule, a progressing action of zero duration (Eq. 12 divides by it)."""
    problems: list[str] = []
    utility = utility or UtilityFunction()
    for actions in itertools.product(*(a.action_names for a in iteration.agents)):
        profile = iteration.profile(actions)
        try:
            progress = tuple(iteration.constraint.task_progress(profile, i) for i in range(len(actions)))
        except Exception as exc:  # a user's constraint: report, do not crash
            problems.append(f"constraint raised {type(exc).__name__}: {exc} at profile {profile}")
            continue
        for i, g in enumerate(progress):
            problems.extend(progress_problems(iteration, profile, i, g, durations=False))
        if metrics is None:
            continue
        for i in range(len(actions)):
            try:
                r = metrics.reward(profile, i, progress, iteration)
            except HrcoptError as exc:
                problems.append(f"reward of {iteration.agents[i].name} at {profile}: {exc}")
                continue
            except Exception as exc:
                problems.append(f"reward rule raised {type(exc).__name__}: {exc} at {profile}")
                continue
            if not isinstance(r, (int, float)) or not math.isfinite(r):
                problems.append(f"reward of {iteration.agents[i].name} at {profile} is {r!r}; expected a finite number")
        try:
            values = utility.action_utilities(iteration, metrics, actions)
        except HrcoptError as exc:
            problems.append(f"utility at {profile}: {exc}")
            continue
        if not all(math.isfinite(v) for v in values):
            problems.append(f"utilities at {profile} are {values}; expected finite numbers")
    return problems


def progress_problems(iteration: Iteration, profile: ActionProfile, agent: int, progress: float,
                      durations: bool = True) -> list[str]:
    """What is wrong with G = ``progress`` of agent ``agent``'s action in ``profile`` (a full or
    partial profile): outside {-1, 0, 1} (Table 2's scale) or, with ``durations``, a
    progressing action that does not last more than 0 s (Eq. 12 divides by it)."""
    who, action = iteration.agents[agent], profile.actions[agent]
    if progress not in (-1, 0, 1):
        return [f"G of {who.name}'s {action!r} at {profile} is {progress!r}; expected -1, 0 or 1"]
    if durations and progress != 0 and not who.action(action).duration > 0:
        return [f"utility at {profile}: an action with task progress G={progress:g} must last > 0 s (Eq. 12 divides by it)"]
    return []


def check_iteration(iteration: Iteration, metrics: MetricSet | None = None, utility: UtilityFunction | None = None) -> None:
    """Raise InvalidGameError listing every problem of :func:`iteration_problems`."""
    raise_problems(iteration_problems(iteration, metrics, utility))


def raise_problems(problems: list[str]) -> None:
    """Raise InvalidGameError listing ``problems`` (nothing when there is none)."""
    if problems:
        raise InvalidGameError(f"{len(problems)} problem(s) in the iteration: " + "; ".join(problems[:10]))


def metric_set_problems(task, metrics: MetricSet, iteration: Iteration | None = None) -> list[str]:  # noqa: ANN001 - a Task
    """What is wrong with using ``metrics`` on ``task``: a rule that names an action no agent of
    the task has (rules list the actions they name in ``action_names``), or a problem of
    ``iteration`` (default: the initial state's; give one with the quantities the metric set
    reads) by :func:`iteration_problems`."""
    known = {a for agent in task.agents for a in agent.action_names}
    problems = []
    for term in metrics.terms:
        for name in getattr(term.rule, "action_names", ()) or ():
            if name not in known:
                problems.append(f"metric set {metrics.name!r} names the action {name!r}, which no agent of the task has "
                                f"(actions: {', '.join(sorted(known))})")
    if problems:
        return problems
    iteration = task.initial_state().iteration() if iteration is None else iteration
    missing = [q.name for q in metrics.quantities if q.name not in iteration.quantities]
    if missing:
        has = ", ".join(iteration.quantities) or "none"
        return [f"metric set {metrics.name!r} reads {', '.join(missing)}, which the iteration does not provide (its "
                f"quantities: {has}); give the iteration with them (a robot computes them from the humans' models: "
                "FrameworkRobot(metrics, humans=...).iteration(state))"]
    return iteration_problems(iteration, metrics)


def check_metric_set(task, metrics: MetricSet, iteration: Iteration | None = None) -> None:  # noqa: ANN001 - a Task
    """Raise InvalidGameError listing every problem of :func:`metric_set_problems`."""
    problems = metric_set_problems(task, metrics, iteration)
    if problems:
        raise InvalidGameError(f"{len(problems)} problem(s) with metric set {metrics.name!r} on this task: " + "; ".join(problems[:10]))
