"""Scenario files: a task, its metrics and its decision function written as data (TOML).

A scenario file says everything Eq. 6 and Eq. 7 need, without Python:

* the agents {N} in their order, ``sequential`` or ``simultaneous``, each with its feasible
  actions {A_i} (Eq. 4): a name, a duration t_{A_{i,a}}, a task progress G (Table 2), possibly
  depending on the other agents' actions and on the task's state, and the task units it
  completes (N_c of Eq. 15);
* the metric sets ({M}, {R}, {eps}): each term names its metrics (from the catalogue of
  :mod:`hrcopt.metrics`), a weight eps and a reward rule: a catalogue rule by name
  (``faster-agent-yields`` is Eq. 13, ...) or a *comparison table*;
* named quantities the rules read: numbers, or the expected time per task unit of a metric set
  (Eq. 15, which is how C3 chooses between C1 and C2);
* the human's behaviour (action probabilities, Sec. 5.4.1), the method M and strategy S by name
  (Eq. 6), the agents whose actions the robot observes before deciding;
* with a ``[task]`` table, a multi-turn task: the units to complete, named flags the state
  keeps, the effect of each action on the state, when an action is legal and when the task is
  complete; then the task is simulated, evaluated exactly and optimised by the generic engine.

The package is split by job: :mod:`~hrcopt.scenario.reader` reads and validates the document,
:mod:`~hrcopt.scenario.rules` is the small interpreter of the data-driven rules,
:mod:`~hrcopt.scenario.model` is the scenario and its task, :mod:`~hrcopt.scenario.documents` the
documents the commands print from it (``run_document``, ``simulation_document``...),
:mod:`~hrcopt.scenario.grid` the paper's grid study (Sec. 5.4.3) of the file's task.
"""

from hrcopt.scenario.documents import (
    compare_document,
    optimize_document,
    run_document,
    simulation_document,
    solution_document,
)
from hrcopt.scenario.model import Scenario, ScenarioState, ScenarioTask, SimulationSpec, TaskSpec
from hrcopt.scenario.reader import SCENARIO_DIR, load_scenario, parse_scenario, read_document, shipped_scenarios
from hrcopt.scenario.rules import (
    ActionEffect,
    Case,
    ComparisonRule,
    Condition,
    Effect,
    StateTest,
    TableConstraint,
    Term,
)

__all__ = [
    "SCENARIO_DIR", "ActionEffect", "Case", "ComparisonRule", "Condition", "Effect", "Scenario", "ScenarioState",
    "ScenarioTask", "SimulationSpec", "StateTest", "TableConstraint", "TaskSpec", "Term", "compare_document",
    "load_scenario", "optimize_document", "parse_scenario", "read_document", "run_document", "shipped_scenarios",
    "simulation_document", "solution_document",
]
