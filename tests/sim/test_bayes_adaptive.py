"""The Bayes-adaptive robot against theory: never worse in expectation than the posterior-mean
robot on its population (exact values), never worse than any other count-dependent robot
(random ones), the layers' exact values equal the exact evaluator and the Monte Carlo of the
core turn loop, the urn's value is the average over the population's humans (de Finetti), the
brackets hold, and the robot works on a task that is not the paper's."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from hrcopt.core.agents import Action, Agent
from hrcopt.core.utility import Iteration
from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.bayesian import DirichletHuman
from hrcopt.methods.tabular import tabulate
from hrcopt.sim.adaptive import simulate_adaptive
from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot, compare_on_population, count_layers, play_bayes_game
from hrcopt.sim.exact import evaluate
from hrcopt.sim.optimal import optimal_robot
from hrcopt.tasks.assembly import AssemblyTask, AssemblyTeamTask, Durations


#: the posterior-mean robot's estimate is rounded to this grid in the fast tests (0.01 by default: 100 times
#: more plans to solve)
COARSE = 0.05


def assembly(cubes: int, ratio: float = 5.0, passes: float = 0.0, correction: str = "immediate") -> AssemblyTask:
    return AssemblyTask(Durations.from_ratio(ratio).with_passes(human=passes), cubes, correction)


def test_count_layers_hold_every_count_vector_once():
    layers = count_layers(3, 6)
    for N, v in enumerate(layers.vectors):
        assert v.shape == ((N + 1) * (N + 2) // 2, 3) and np.all(v.sum(axis=1) == N)
        assert len({tuple(r) for r in v}) == v.shape[0]
    for N in range(6):
        for a in range(3):
            step = layers.vectors[N].copy()
            step[:, a] += 1
            assert np.array_equal(layers.vectors[N + 1][layers.up[N][a]], step)
    assert layers.index((1, 2, 0)) == (3, [tuple(r) for r in layers.vectors[3]].index((1, 2, 0)))


CASES = [(4, 5.0, 0.0, (2.0, 1.0, 1.0)), (4, 5.0, 0.0, (1.0, 2.0, 2.0)), (5, 3.0, 15.0, (2.0, 1.0, 1.0)),
         (3, 1.5, 0.0, (1.5, 1.5, 2.0)), (5, 4.0, 0.0, (3.0, 1.0, 1.0))]


@pytest.mark.parametrize("cubes, ratio, passes, alpha", CASES)
def test_never_worse_than_the_posterior_mean_robot_on_its_population(cubes, ratio, passes, alpha):
    robot = BayesAdaptiveRobot(assembly(cubes, ratio, passes), DirichletHuman(alpha), horizon=30, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.value <= pm.value + 1e-9 * pm.value
    assert bayes.low <= bayes.high and pm.low <= pm.high


def test_the_gain_is_real_somewhere():
    robot = BayesAdaptiveRobot(assembly(4, 5.0), DirichletHuman((2.0, 1.0, 1.0)), horizon=40, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert pm.value - bayes.value > 0.5  # seconds, exactly on P_H


def test_never_worse_than_random_count_dependent_robots():
    robot = BayesAdaptiveRobot(assembly(3, 3.0, 15.0), DirichletHuman((1.5, 1.0, 1.0)), horizon=12, resolution=COARSE)
    stack = np.stack([robot.frontier["W"]], axis=2)
    best, _ = robot._run(stack, None, robot.policy)
    rng = np.random.default_rng(0)
    t = robot.table
    width = np.array([len(t.legal[n]) for n in t.decisions])
    for _ in range(30):
        random_policy = (rng.random(robot.policy.shape) * width[:, None]).astype(np.int64)
        mixed = np.where(rng.random(robot.policy.shape) < 0.2, random_policy, robot.pm_policy)
        for policy in (random_policy, mixed):
            value, _ = robot._run(stack, None, policy)
            assert best[0] <= value[0] + 1e-9


def test_a_fixed_plan_is_valued_as_the_exact_evaluator_values_it():
    task = assembly(4, 3.0, 15.0)
    mean = np.array([0.5, 0.3, 0.2])
    robot = BayesAdaptiveRobot(task, DirichletHuman(tuple(1e7 * mean)), horizon=8)  # the estimate never moves
    plan = optimal_robot(task, None, {"human": HumanModel(0.5, 0.3)}, robot.table).policy
    assert np.all(robot.pm_policy == plan[robot.table.decisions][:, None])
    for theta in ([0.6, 0.2, 0.2], [0.2, 0.5, 0.3]):
        p = robot.table.chance_probabilities(lambda s, a, th=theta: HumanModel(th[0], th[1]).action_probabilities(s, a))
        exact = evaluate(robot.table, p, plan, ("number_of_human_errors",))
        values = robot.human_values(np.array([theta]))
        errors = robot.human_values(np.array([theta]), ("posterior-mean",), "number_of_human_errors")
        assert values["posterior-mean"][0] == pytest.approx(exact.mean, rel=1e-10)
        assert errors["posterior-mean"][0] == pytest.approx(exact.measures["number_of_human_errors"], rel=1e-9)


def test_exact_values_agree_with_the_games_of_the_core_turn_loop():
    task = assembly(4, 5.0)
    robot = BayesAdaptiveRobot(task, DirichletHuman((2.0, 1.0, 1.0)), horizon=30, resolution=COARSE)
    human = HumanModel(0.45, 0.25)
    exact = robot.human_values(np.array([[0.45, 0.25, 0.30]]))
    pm = simulate_adaptive(robot.continuation, human, games=4000, seed=3)
    assert abs(pm.adaptive.mean - exact["posterior-mean"][0]) < 4 * pm.adaptive.time.std() / np.sqrt(4000)
    rng = np.random.default_rng(8)
    times = [play_bayes_game(robot, human.sample(rng, 200))[0] for _ in range(1500)]
    assert abs(np.mean(times) - exact["bayes-adaptive"][0]) < 4 * np.std(times) / np.sqrt(len(times))


@pytest.mark.parametrize("humans", [pytest.param(3000), pytest.param(20000, marks=pytest.mark.slow)])
def test_the_urn_is_the_average_over_the_population_and_the_bracket_holds(humans):
    robot = BayesAdaptiveRobot(assembly(3, 3.0), DirichletHuman((4.0, 2.0, 2.0)), horizon=25, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.high - bayes.low < 1e-3 * bayes.value
    theta = np.random.default_rng(2).dirichlet((4.0, 2.0, 2.0), humans)
    values = robot.human_values(theta)
    for name, v in (("bayes-adaptive", bayes), ("posterior-mean", pm)):
        mc = values[name]
        se = mc.std() / np.sqrt(mc.size)
        assert v.low - 4 * se <= mc.mean() <= v.high + 4 * se


def test_deferred_corrections_and_the_comparison_on_humans():
    robot = BayesAdaptiveRobot(assembly(3, 4.0, 0.0, "deferred"), DirichletHuman((2.0, 1.0, 1.5)), horizon=20, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.value <= pm.value + 1e-9
    comparison = compare_on_population(robot, 40, np.random.default_rng(1), {"cubes": 3})
    rows = {r["robot"]: r for r in comparison.summary()}
    oracle = comparison.per_human["optimal (knows the human)"]
    for name, values in comparison.per_human.items():
        assert np.all(values >= oracle - 1e-6), name  # nobody beats the optimum that knows the human
    assert rows["optimal (knows the human)"]["regret"] == 0.0 and rows["bayes-adaptive"]["cubes"] == 3
    assert set(rows) == {"bayes-adaptive", "posterior-mean", "C3 (knows the human)", "C3 (population mean)",
                         "optimal (population mean)", "optimal (knows the human)"}


# -- a task that is not the paper's: two human actions, a tray of three parts -----------------------------
@dataclass(frozen=True)
class Progress:
    robots: tuple[str, ...] = ("arm",)

    def task_progress(self, profile, agent):  # noqa: ANN001, ANN201
        return 1.0 if profile.actions[agent] == "pick" else 0.0


@dataclass(frozen=True)
class Tray:
    task: object = field(compare=False, hash=False)
    parts: int = 0

    @property
    def complete(self) -> bool:
        return self.parts >= 3

    def iteration(self):  # noqa: ANN201
        return Iteration(self.task.agents, Progress(), 40.0, "sequential", state=self)

    def legal_actions(self, agent: int):  # noqa: ANN201
        return self.task.agents[agent].action_names

    def apply(self, agent: int, action: str):  # noqa: ANN201
        return Tray(self.task, self.parts + (action == "pick"))

    def __hash__(self) -> int:
        return hash(self.parts)

    def __eq__(self, other) -> bool:  # noqa: ANN001
        return isinstance(other, Tray) and other.parts == self.parts


class TrayTask:
    name = "tray"
    order = "sequential"
    agents = (Agent("operator", "human", (Action("pick", 10.0, units=1.0), Action("idle", 5.0))),
              Agent("arm", "robot", (Action("pick", 30.0, units=1.0), Action("idle", 0.0))))
    metric_sets: dict = {}
    behaviour: dict = {}

    def initial_state(self) -> Tray:
        return Tray(self)


def test_any_finite_task_with_one_human():
    task = TrayTask()
    assert tabulate(task).n_states == 3
    robot = BayesAdaptiveRobot(task, DirichletHuman((1.5, 1.5), None, ("pick", "idle")), horizon=25, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.value <= pm.value + 1e-9 and np.isfinite(bayes.high)
    values = robot.human_values(np.array([[0.9, 0.1], [0.2, 0.8]]))
    assert values["bayes-adaptive"].shape == (2,)


def test_bad_input_raises_our_errors():
    with pytest.raises(InvalidGameError, match="one human"):
        BayesAdaptiveRobot(AssemblyTeamTask(), DirichletHuman(), horizon=5, human="human1")
    with pytest.raises(InvalidGameError, match="horizon"):
        BayesAdaptiveRobot(assembly(2), DirichletHuman(), horizon=0)
    with pytest.raises(InvalidGameError, match="weights >= 0"):
        BayesAdaptiveRobot(assembly(2), DirichletHuman(), horizon=5, objective={"time": 1.0, "effort": -0.5})
    robot = BayesAdaptiveRobot(assembly(2), DirichletHuman(), horizon=5)
    with pytest.raises(InvalidGameError, match="probabilities"):
        robot.human_values(np.array([[0.5, 0.2]]))


@pytest.mark.slow
def test_never_worse_at_the_default_resolution_on_five_cubes():
    for alpha in ((1.0, 1.0, 1.0), (2.0, 1.0, 1.0), (1.0, 2.0, 2.0)):
        robot = BayesAdaptiveRobot(assembly(5, 3.0, 15.0), DirichletHuman(alpha), horizon=60)
        bayes, pm = robot.population_values()
        assert bayes.value <= pm.value + 1e-9 * pm.value
