"""Performance metrics {M} (Table 1, Table S1), reward rules {R} and named metric sets (Eq. 7).

* :mod:`hrcopt.metrics.catalogue`: the metrics of Table S1 and how a played task measures them;
* :mod:`hrcopt.metrics.rules`: reward rules (Eq. 13, 14, ...) and the quantities they read
  (Eq. 15);
* :mod:`hrcopt.metrics.sets`: the registry of metric sets (C1, C2, C3 and the user's own).
"""

from hrcopt.metrics.catalogue import (
    ADDITIVE_METRICS,
    CATALOGUE,
    ISO_GUTTER_COMFORT,
    METRIC_ALIASES,
    POSTURE,
    TASK_TYPES,
    ComfortRange,
    additive_metrics,
    declared_metrics,
    Metric,
    get_metric,
    human_effort,
    human_idle_time,
    iteration_cost,
    measure_all,
    metric_name,
    metrics_for,
    number_of_actions,
    number_of_human_errors,
    number_of_robot_errors,
    parse_weights,
    posture,
    posture_discomfort,
    register_metric,
    stage_weights,
    time_to_completion,
)
from hrcopt.metrics.rules import (
    REWARD_RULES,
    ConstantReward,
    ExpectedTimeRule,
    FasterAgentYields,
    FixedQuantity,
    PostureComfortReward,
    RuleSpec,
    TimePerUnit,
    register_reward_rule,
    reward_rule,
)
from hrcopt.metrics.sets import C1, C2, C3, METRIC_SETS, get_metric_set, metric_set_names, register_metric_set

__all__ = [
    "ADDITIVE_METRICS", "C1", "C2", "C3", "CATALOGUE", "ComfortRange", "ConstantReward", "ExpectedTimeRule",
    "FasterAgentYields", "FixedQuantity", "ISO_GUTTER_COMFORT", "METRIC_ALIASES", "METRIC_SETS", "Metric", "POSTURE", "additive_metrics", "declared_metrics",
    "PostureComfortReward", "REWARD_RULES", "RuleSpec", "TASK_TYPES", "TimePerUnit", "get_metric", "get_metric_set",
    "human_effort", "human_idle_time", "iteration_cost", "measure_all", "metric_name", "metric_set_names", "metrics_for",
    "number_of_actions", "number_of_human_errors", "number_of_robot_errors", "parse_weights", "posture",
    "posture_discomfort", "register_metric", "register_metric_set", "register_reward_rule", "reward_rule",
    "stage_weights", "time_to_completion",
]
