"""What a fitted population predicts: ``hrcopt study predict``.

For the study's puzzles (their sizes and the sessions' accounted durations, Table 3's), or the
task its sessions played (a scenario file's, registered by reading the file: its parameters as
the sessions recorded them, its units), the
expected task time and the expected number of human errors of each robot, for the
participants of the fitted population (:class:`~hrcopt.humans.population.PopulationModel`),
with intervals that carry the uncertainty about the population itself:

1. draw the population's alpha from its posterior (``draws`` times), and for each, ``per_draw``
   participants theta ~ Dirichlet(alpha);
2. evaluate each robot against each participant exactly (:mod:`hrcopt.sim.exact` for a fixed
   policy; the layers of :mod:`hrcopt.sim.bayes_adaptive` for the learning robots);
3. summarise: the *population mean* (per alpha, the mean over its participants: its central
   interval over the alpha draws is the credible interval of the population's expected time),
   and a *new participant* (the mean over all participants, and the central interval of the
   participants' expected times: the spread between people, with the population's uncertainty).

The puzzle is played on its real rules (:class:`~hrcopt.tasks.assembly.AssemblyTask` without
``last_slot_errors``: no error on the last empty slot, as the fit counted the human's choices),
by every robot, the learning ones (``adaptive``, ``bayes``) too.

Robots: any metric set (C1, C2, C3, a user's), planned on the population's mean when it reads
quantities (C3's Eq. 15): the robot one would deploy; ``optimal``, the optimum (Eq. 8) for the
population's mean; ``oracle``, the optimum that knows each participant's probabilities (the
paper's assumption for C3, a bound nobody reaches); ``adaptive``, the posterior-mean robot
learning from the population's prior (:mod:`hrcopt.sim.adaptive`); ``bayes``, the
Bayes-adaptive robot. Differences to C1 are computed participant by participant (paired).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrcopt.errors import HrcoptError, InvalidGameError, UnknownNameError
from hrcopt.humans.bayesian import model_of_probabilities
from hrcopt.humans.population import PopulationModel
from hrcopt.metrics import get_metric_set
from hrcopt.study.decisions import PAPER_STUDY_DURATIONS
from hrcopt.study.plays import PUZZLE_TASK
from hrcopt.tasks.assembly import PAPER_METRIC_SETS, REFERENCE_SET, AssemblyTask, Durations

__all__ = ["LEARNERS", "Prediction", "predict"]

TIME = "time_to_completion"
ERRORS = "number_of_human_errors"
SPECIAL = ("optimal", "oracle", "adaptive", "bayes")
LEARNERS = {"adaptive": "posterior-mean", "bayes": "bayes-adaptive"}


@dataclass(frozen=True)
class Prediction:
    """Per (puzzle, robot): the exact expected time and human errors of every drawn
    participant (``time[puzzle][robot]`` [draws, per_draw])."""

    puzzles: tuple[dict, ...]
    robots: tuple[str, ...]
    time: dict[str, dict[str, np.ndarray]]
    errors: dict[str, dict[str, np.ndarray]]
    durations: Durations | None
    level: float
    seed: int
    horizon: int
    labels: dict[str, Any] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """One row per (puzzle, robot): population mean (interval over the alpha draws), new
        participant (mean and interval over participants), saving against C1 when C1 is
        among the robots, and the same for the human errors."""
        lo, hi = (1 - self.level) / 2, (1 + self.level) / 2
        out = []
        for p in self.puzzles:
            key = p["id"]
            base = self.time[key].get(REFERENCE_SET)
            for robot in self.robots:
                t, e = self.time[key][robot], self.errors[key][robot]
                row: dict[str, Any] = {"puzzle": key, "cubes": p["cubes"], "robot": robot}
                for name, values in (("time_s", t), ("human_errors", e)):
                    per_alpha = values.mean(axis=1)
                    row[f"{name}"] = float(values.mean())
                    row[f"{name}_population_low"], row[f"{name}_population_high"] = (float(x) for x in np.quantile(per_alpha, [lo, hi]))
                    row[f"{name}_participant_low"], row[f"{name}_participant_high"] = (float(x) for x in np.quantile(values, [lo, hi]))
                if base is not None:
                    saved = base - t
                    row["saved_vs_C1_s"] = float(saved.mean())
                    row["saved_vs_C1_low"], row["saved_vs_C1_high"] = (float(x) for x in np.quantile(saved.mean(axis=1), [lo, hi]))
                    row["saved_vs_C1_pct"] = float(100 * saved.mean() / base.mean())
                out.append(row)
        return out

    def document(self) -> dict[str, Any]:
        draws, per = next(iter(next(iter(self.time.values())).values())).shape
        return {"level": self.level, "seed": self.seed, "draws": draws, "participants_per_draw": per, "horizon": self.horizon,
                "human_time": None if self.durations is None else list(self.durations.human),
                "robot_time": None if self.durations is None else list(self.durations.robot),
                "robots": list(self.robots), "puzzles": list(self.puzzles), "rows": self.rows(), **self.labels}


def _robots(names: Sequence[str], task: Any = None) -> tuple[str, ...]:
    out = []
    for n in names:
        n = n.strip()
        if not n:
            continue
        if n not in SPECIAL:
            try:
                n = get_metric_set(n, task).name
            except UnknownNameError:
                raise UnknownNameError(f"unknown robot {n!r}; expected a metric set (C1, C2, C3, ...) or one of "
                                       f"{', '.join(SPECIAL)}") from None
        if n not in out:
            out.append(n)
    if not out:
        raise UnknownNameError("no robot to predict; give e.g. C1,C2,C3,optimal")
    return tuple(out)


def study_puzzles(model: PopulationModel) -> tuple[dict, ...]:
    """The study puzzles of the fitted data (id and cubes), or the paper's sizes 2-5; for a
    task's population without them (a population written by hand), the task with its units."""
    found = [p for p in model.study.get("puzzles", []) if p.get("kind", "study") == "study"]
    if found:
        return tuple({"id": str(p["id"]), "cubes": int(p["cubes"])} for p in found)
    if model.task not in (None, PUZZLE_TASK):
        from hrcopt.tasks import get_task

        return ({"id": model.task, "cubes": int(get_task(model.task, **dict(model.study.get("task_parameters", {}))).units)},)
    return tuple({"id": f"{n}-cubes", "cubes": n} for n in (2, 3, 4, 5))


def study_task(model: PopulationModel, cubes: int, durations: Durations | None, correction: str,
               last_slot_errors: bool = False) -> Any:
    """The task a prediction plays: the puzzle of ``cubes`` (the assembly task with the
    ``durations``, on the real puzzle's rules: no error on the last empty slot, the rule the fit
    counted; ``last_slot_errors`` for the paper's simulation model, Sec. 5.4), or the model's
    task (:func:`hrcopt.tasks.get_task`, with the parameters its sessions recorded) with
    ``cubes`` units."""
    if model.task in (None, PUZZLE_TASK):
        return AssemblyTask(durations, cubes, correction, last_slot_errors)
    from hrcopt.tasks import get_task

    parameters = dict(model.study.get("task_parameters", {}))
    task = get_task(model.task, **parameters)
    if getattr(task, "units", cubes) != cubes:
        task = get_task(model.task, **{**parameters, "units": cubes})
    return task


def study_durations(model: PopulationModel) -> Durations:
    """The accounted durations of the fitted sessions (Table 3's: t_h 20 s, t_r 60 s, a robot
    pass 20 s), or the paper's study's."""
    h, r = model.study.get("human_times"), model.study.get("robot_times")
    if h is None or r is None:
        return PAPER_STUDY_DURATIONS
    return Durations(tuple(h), tuple(r))


def predict(model: PopulationModel, robots: Sequence[str] = (*PAPER_METRIC_SETS, "optimal"), puzzles: Sequence[dict] | None = None,
            durations: Durations | None = None, draws: int = 200, per_draw: int = 10, seed: int = 1, level: float = 0.9,
            horizon: int = 40, correction: str = "immediate") -> Prediction:
    """The prediction of the module docstring. ``puzzles``: dicts with ``id`` and ``cubes``
    (default: the fitted study's); ``durations`` (default: its accounted ones)."""
    from hrcopt.methods.tabular import tabulate
    from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot
    from hrcopt.sim.exact import evaluate_batch
    from hrcopt.sim.optimal import optimal_robot
    from hrcopt.tasks.decisions import FrameworkRobot

    puzzle = model.task in (None, PUZZLE_TASK)
    if puzzle and model.actions != AssemblyTask().agents[0].action_names:
        raise HrcoptError(f"study predict plays the assembly task, whose human plays g, w, b; the model is over "
                          f"{', '.join(model.actions)}")
    for name, value in (("draws", draws), ("per_draw", per_draw)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 100_000:
            raise HrcoptError(f"{name} must be an integer in 1..100000, got {value!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise HrcoptError(f"seed must be an integer >= 0, got {seed!r}")
    if not 0 < level < 1:
        raise HrcoptError(f"level must be in (0, 1), got {level!r}")
    puzzles = tuple(study_puzzles(model) if puzzles is None else puzzles)
    durations = (study_durations(model) if puzzle else None) if durations is None else durations
    names = _robots(robots, None if puzzle else study_task(model, int(puzzles[0]["cubes"]), durations, correction))
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    alphas = model.sample_alpha(rng, int(draws))
    theta = np.array([rng.dirichlet(a, size=int(per_draw)) for a in alphas]).reshape(-1, len(model.actions))
    humans = [model_of_probabilities(th, model.actions) for th in theta]
    mean_model = model.behaviour()
    time: dict[str, dict[str, np.ndarray]] = {}
    errors: dict[str, dict[str, np.ndarray]] = {}
    by_size: dict[int, tuple[dict, dict]] = {}
    for p in puzzles:
        cubes = int(p["cubes"])
        if cubes not in by_size:
            task = study_task(model, cubes, durations, correction)
            table = tabulate(task)
            probs = np.stack([table.chance_probabilities(lambda s, a, h=h: h.action_probabilities(s, a)) for h in humans])
            t_out: dict[str, np.ndarray] = {}
            e_out: dict[str, np.ndarray] = {}
            learners = [LEARNERS[n] for n in names if n in LEARNERS]
            bayes = BayesAdaptiveRobot(task, model.prior(), horizon) if learners else None
            for name in names:
                if name in LEARNERS:
                    t_out[name] = bayes.human_values(theta, (LEARNERS[name],))[LEARNERS[name]]  # type: ignore[union-attr]
                    e_out[name] = bayes.human_values(theta, (LEARNERS[name],), ERRORS)[LEARNERS[name]]  # type: ignore[union-attr]
                    continue
                if name == "optimal":
                    policy = optimal_robot(task, None, {model.human: mean_model}, table).policy[None]
                elif name == "oracle":
                    policy = np.stack([optimal_robot(task, None, {model.human: h}, table).policy for h in humans])
                else:
                    metrics = get_metric_set(name, task)
                    policy = table.policy_from(FrameworkRobot(metrics, humans={model.human: mean_model}))[None]
                try:
                    results = evaluate_batch(table, probs, policy, (ERRORS,))
                except InvalidGameError as exc:
                    raise HrcoptError(f"robot {name}: {exc}: a participant drawn from the population almost never acts to "
                                      f"complete the task (its concentration, {model.concentration:.2g}, is that of few "
                                      "sessions); fit more sessions") from None
                t_out[name] = np.array([r.mean for r in results])
                e_out[name] = np.array([r.measures[ERRORS] for r in results])
            by_size[cubes] = (t_out, e_out)
        t_out, e_out = by_size[cubes]
        time[p["id"]] = {k: v.reshape(int(draws), int(per_draw)) for k, v in t_out.items()}
        errors[p["id"]] = {k: v.reshape(int(draws), int(per_draw)) for k, v in e_out.items()}
    return Prediction(puzzles, names, time, errors, durations, float(level), int(seed), int(horizon),
                      {"model": model.path, "correction": correction, "task": model.task or PUZZLE_TASK,
                       **({"last_slot_errors": False} if puzzle else {})})
