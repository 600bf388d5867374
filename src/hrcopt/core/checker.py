"""A checker for a user's own task (in the spirit of Gymnasium's env checker): it evaluates the
constraint {G}, every reward rule {R} and the utility f_u (Eq. 7) on every action profile of an
iteration and says exactly what is wrong, before a decision ever depends on it."""

from __future__ import annotations

import itertools
import math

from hrcopt.core.utility import Iteration, MetricSet, UtilityFunction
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
            if g not in (-1, 0, 1):
                problems.append(f"G of {iteration.agents[i].name}'s {actions[i]!r} at {profile} is {g!r}; expected -1, 0 or 1")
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


def check_iteration(iteration: Iteration, metrics: MetricSet | None = None, utility: UtilityFunction | None = None) -> None:
    """Raise InvalidGameError listing every problem of :func:`iteration_problems`."""
    problems = iteration_problems(iteration, metrics, utility)
    if problems:
        raise InvalidGameError(f"{len(problems)} problem(s) in the iteration: " + "; ".join(problems[:10]))
