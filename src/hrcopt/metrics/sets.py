"""The registry of named metric sets ({M}, {R}, {eps} of Eq. 7): the paper's C1, C2 and C3, and
the user's own.

Everything that takes "a metric set" takes one :class:`~hrcopt.core.utility.MetricSet`; a
name ("C2") is looked up with :func:`get_metric_set`, first among the task's own metric sets
(a scenario file's), then in this registry. ``register_metric_set`` adds a user's own.

* C1 (Sec. 5.2): the state of the art, no performance metric: R = 1.
* C2 (Eq. 13): time to completion: the slower agent does not interfere with a faster agent's
  good action.
* C3 (Eq. 14, 15): time to completion considering the probability of human errors: Eq. 13 when
  the expected time per task unit under C2 is below that under C1 (t_C2 < t_C1), else C1.
  It reads the quantities t_C1 and t_C2, which the robot computes from the humans'
  behaviour; no other set needs a human model.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hrcopt.core.registry import Registry
from hrcopt.core.utility import MetricSet, Quantity, WeightedReward
from hrcopt.errors import UnknownNameError
from hrcopt.metrics.rules import REWARD_RULES, ExpectedTimeRule, FasterAgentYields, RuleSpec, TimePerUnit

C1 = MetricSet("C1", (), "state of the art (Sec. 5.2): no performance metric, R = 1")
C2 = MetricSet(
    "C2",
    (WeightedReward(("time_to_completion",), FasterAgentYields()),),
    "time to completion (Eq. 13): the slower agent does not interfere with a well-doing human",
)
C3 = MetricSet(
    "C3",
    (WeightedReward(("time_to_completion", "number_of_human_errors"),
                    ExpectedTimeRule(TimePerUnit("t_C1", C1), TimePerUnit("t_C2", C2))),),
    "time to completion considering the probability of human errors (Eq. 14, 15)",
)



def _expected_time(quantities: Mapping[str, Quantity] | None = None) -> ExpectedTimeRule:
    """The ``expected-time`` rule (Eq. 14); its quantities default to Eq. 15 under C1 and C2."""
    found = dict(quantities or {})
    return ExpectedTimeRule(found.get("t_C1", TimePerUnit("t_C1", C1)), found.get("t_C2", TimePerUnit("t_C2", C2)))


REWARD_RULES.register(RuleSpec("expected-time", _expected_time, {},
                               "Eq. 14: Eq. 13 when t_C2 < t_C1 (Eq. 15), else R = 1; reads the quantities t_C1, t_C2 "
                               "(by default Eq. 15 under C1 and C2)", ("t_C1", "t_C2")))

METRIC_SETS: Registry[MetricSet] = Registry("metric set", MetricSet, {m.name: m for m in (C1, C2, C3)})


def register_metric_set(metrics: MetricSet, replace: bool = False) -> MetricSet:
    """Make ``metrics`` available by its name everywhere a metric set is named (the command
    line, the service, the study); a name already taken needs ``replace=True``."""
    return METRIC_SETS.register(metrics, replace=replace)


def metric_set_names(task: Any = None) -> tuple[str, ...]:
    """The names a metric set can be given by: the task's own, then the registry's."""
    own = tuple(getattr(task, "metric_sets", {}) or {}) if task is not None else ()
    return tuple(dict.fromkeys((*own, *METRIC_SETS)))


def get_metric_set(name: str | MetricSet, task: Any = None) -> MetricSet:
    """The metric set called ``name`` (the task's own first, then the registry), or the given
    MetricSet itself. UnknownNameError lists the names known."""
    if isinstance(name, MetricSet):
        return name
    own: Mapping[str, MetricSet] = getattr(task, "metric_sets", {}) or {} if task is not None else {}
    if isinstance(name, str):
        if name in own:
            return own[name]
        if name in METRIC_SETS:
            return METRIC_SETS[name]
        upper = name.upper()
        if upper in METRIC_SETS and upper not in own:
            return METRIC_SETS[upper]
    raise UnknownNameError(f"unknown metric set {name!r}; expected one of {', '.join(metric_set_names(task))}")
