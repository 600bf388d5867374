"""A population of humans: the file that ``hrcopt study fit`` writes and that every command
reading a human model accepts, and its loader.

Sec. 5.4.1 says that I1, I2 and I3 "are variable from one participant to another". A
:class:`PopulationModel` says how: each participant's action probabilities are drawn from a
Dirichlet(alpha) over the human's actions (g, w, b for the assembly task, any actions for
another task), with the uncertainty about alpha kept as draws from its posterior; each action
lasts a lognormal time. It is also a behaviour model (:meth:`PopulationModel.action_probabilities`:
the population's mean probabilities, what C3's Eq. 15 and the optimal robot plan on) and gives
the prior of a robot that learns its human (:meth:`PopulationModel.prior`).

Two file forms, one loader (:func:`load_human_model`):

* a fitted model (JSON, ``"format": "hrcopt-human-model"``), written by
  :mod:`hrcopt.study.fit`: the posterior draws of alpha, each participant's posterior, the
  durations, the checks;
* a population written by hand (TOML), e.g. to simulate a study::

      [population]
      actions = ["g", "w", "b"]
      mean = { g = 0.6, w = 0.2, b = 0.2 }   # or alpha = { g = 4.8, w = 1.6, b = 1.6 }
      concentration = 8                      # sum of alpha: how alike the participants are

      [durations]                            # optional: lognormal per action (seconds)
      g = { median_s = 7, sigma = 0.4 }      # or mu = log(median), sigma

:func:`behaviour_probabilities` is what a scenario file's ``[behaviour]`` calls with a file name.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hrcopt.core.agents import Agent
from hrcopt.errors import HrcoptError
from hrcopt.files import read_text
from hrcopt.humans.bayesian import DirichletHuman, model_of_probabilities
from hrcopt.humans.durations import LognormalDuration
from hrcopt.humans.fitting import predictive_dirichlet
from hrcopt.humans.model import _over_agent

__all__ = ["FORMAT", "HumanModelFileError", "LognormalDuration", "ParticipantPosterior", "PopulationModel",
           "behaviour_probabilities", "load_human_model", "population_document"]

FORMAT = "hrcopt-human-model"
VERSION = 1


class HumanModelFileError(HrcoptError):
    """A human-model file that cannot be read: the message names the file and the key."""


@dataclass(frozen=True)
class ParticipantPosterior:
    """One participant's fitted probabilities: ``counts`` (turns where every action was
    possible), posterior ``mean`` and central ``interval`` (lower, upper) per action."""

    id: str
    counts: tuple[int, ...]
    mean: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]


@dataclass(frozen=True, eq=False)
class PopulationModel:
    """A population of humans (see the module docstring): ``alpha_draws`` [S, K] draws of the
    Dirichlet's concentrations (one row: known exactly), over ``actions`` of the human
    ``human``; ``durations`` per action (may be empty); the fitted ``participants``; ``study``
    (the accounted durations and the puzzles of the data) and ``source`` as plain data."""

    actions: tuple[str, ...]
    alpha_draws: np.ndarray
    durations: Mapping[str, LognormalDuration] = field(default_factory=dict)
    participants: tuple[ParticipantPosterior, ...] = ()
    human: str = "human"
    task: str | None = None
    study: Mapping[str, Any] = field(default_factory=dict)
    source: Mapping[str, Any] = field(default_factory=dict)
    level: float = 0.9
    path: str | None = None

    def __post_init__(self) -> None:
        actions = tuple(self.actions)
        if len(actions) < 2 or len(set(actions)) != len(actions) or not all(isinstance(a, str) and a for a in actions):
            raise HumanModelFileError(f"a population needs at least two distinct action names, got {self.actions!r}")
        draws = np.asarray(self.alpha_draws, dtype=float)
        if draws.ndim != 2 or draws.shape[1] != len(actions) or draws.shape[0] < 1:
            raise HumanModelFileError(f"alpha draws must be a [draws, {len(actions)}] table, got shape {draws.shape}")
        if not np.all(np.isfinite(draws)) or np.any(draws <= 0):
            raise HumanModelFileError("every alpha (Dirichlet concentration) must be a finite number > 0")
        draws.setflags(write=False)
        object.__setattr__(self, "actions", actions)
        object.__setattr__(self, "alpha_draws", draws)
        unknown = [a for a in self.durations if a not in actions]
        if unknown:
            raise HumanModelFileError(f"durations given for {unknown[0]!r}, which is not one of the actions {', '.join(actions)}")

    # -- as a behaviour model --------------------------------------------------------------------
    @property
    def mean(self) -> np.ndarray:
        """The population's mean probabilities E[alpha / A] (over the draws)."""
        d = self.alpha_draws
        return (d / d.sum(axis=1, keepdims=True)).mean(axis=0)

    @property
    def probabilities(self) -> dict[str, float]:
        return dict(zip(self.actions, (float(x) for x in self.mean)))

    def action_probabilities(self, state: Any, agent: Agent) -> dict[str, float]:
        """The population's mean probabilities on the agent's actions, whatever the state."""
        return _over_agent(self.probabilities, agent, "the population model")

    def behaviour(self) -> Any:
        """The mean as a fixed model, an :class:`~hrcopt.humans.ActionDistribution`."""
        return model_of_probabilities(self.mean, self.actions)

    # -- the population as a prior -------------------------------------------------------------------
    @property
    def alpha(self) -> np.ndarray:
        """The Dirichlet of a participant not yet seen: alpha itself when it is known; otherwise
        the Dirichlet with the posterior predictive's mean and total variance (the predictive is
        a mixture of Dirichlets over the draws)."""
        return predictive_dirichlet(self.alpha_draws)

    @property
    def concentration(self) -> float:
        return float(self.alpha.sum())

    def prior(self) -> DirichletHuman:
        """The robot's belief before it sees its human: Dirichlet(:attr:`alpha`)."""
        return DirichletHuman(tuple(float(a) for a in self.alpha), None, self.actions)

    def sample_alpha(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` draws of alpha (uniformly among the posterior draws)."""
        return self.alpha_draws[rng.integers(0, self.alpha_draws.shape[0], size)]

    def sample_probabilities(self, rng: np.random.Generator, size: int, uncertainty: bool = True) -> np.ndarray:
        """``size`` participants' probabilities [size, K]: alpha drawn from its posterior (or,
        ``uncertainty=False``, the prior :attr:`alpha`), then theta ~ Dirichlet(alpha)."""
        if not isinstance(rng, np.random.Generator):
            raise HrcoptError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        alphas = self.sample_alpha(rng, size) if uncertainty else np.broadcast_to(self.alpha, (size, len(self.actions)))
        return np.array([rng.dirichlet(a) for a in alphas])

    def duration(self, action: str) -> LognormalDuration:
        try:
            return self.durations[action]
        except KeyError:
            raise HumanModelFileError(f"the population has no duration for action {action!r}"
                                      + (f" ({self.path})" if self.path else "")) from None

    def for_agent(self, agent: Agent) -> PopulationModel:
        """This population, checked against a task's human: the same action names."""
        if tuple(agent.action_names) != self.actions:
            raise HumanModelFileError(
                f"the human model{' ' + repr(self.path) if self.path else ''} is over the actions {', '.join(self.actions)}; "
                f"{agent.kind} {agent.name!r} has {', '.join(agent.action_names)}")
        return self

    def summary(self) -> dict[str, Any]:
        """What commands print about the model they use."""
        return {"path": self.path, "actions": list(self.actions), "mean": self.probabilities,
                "alpha": [float(a) for a in self.alpha], "draws": int(self.alpha_draws.shape[0])}


def population_document(model: PopulationModel) -> dict[str, Any]:
    """The JSON form of a population (the fitted model's file adds its fit's results)."""
    return {
        "format": FORMAT, "version": VERSION, "human": model.human, "task": model.task, "actions": list(model.actions),
        "level": model.level,
        "population": {"alpha": [float(a) for a in model.alpha], "mean": model.probabilities,
                       "alpha_draws": [[float(x) for x in row] for row in model.alpha_draws]},
        "durations": {a: {"distribution": "lognormal", "mu": d.mu, "sigma": d.sigma, "median_s": d.median_s, "mean_s": d.mean_s}
                      for a, d in model.durations.items()},
        "participants": [{"id": p.id, "counts": dict(zip(model.actions, p.counts)), "mean": dict(zip(model.actions, p.mean)),
                          "lower": dict(zip(model.actions, p.lower)), "upper": dict(zip(model.actions, p.upper))}
                         for p in model.participants],
        "study": dict(model.study), "source": dict(model.source),
    }


# -- reading ---------------------------------------------------------------------------------------
def _number(value: Any, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or (positive and value <= 0):
        raise HumanModelFileError(f"{where}: expected a finite number{' > 0' if positive else ''}, got {value!r}")
    return float(value)


def _per_action(value: Any, actions: tuple[str, ...], where: str, positive: bool) -> np.ndarray:
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in actions]
        if unknown:
            raise HumanModelFileError(f"{where}.{unknown[0]}: not one of the actions {', '.join(actions)}")
        missing = [a for a in actions if a not in value]
        if missing:
            raise HumanModelFileError(f"{where}: expected a value for every action, {missing[0]!r} is missing")
        return np.array([_number(value[a], f"{where}.{a}", positive) for a in actions])
    if isinstance(value, (list, tuple)) and len(value) == len(actions):
        return np.array([_number(v, f"{where}[{k}]", positive) for k, v in enumerate(value)])
    raise HumanModelFileError(f"{where}: expected a table (action = value) or a list of {len(actions)} numbers, got {value!r}")


def _durations(table: Any, actions: tuple[str, ...], where: str) -> dict[str, LognormalDuration]:
    if table is None:
        return {}
    if not isinstance(table, Mapping):
        raise HumanModelFileError(f"{where}: expected a table of actions, got {table!r}")
    out = {}
    for a, spec in table.items():
        key = f"{where}.{a}"
        if a not in actions:
            raise HumanModelFileError(f"{key}: not one of the actions {', '.join(actions)}")
        if not isinstance(spec, Mapping):
            raise HumanModelFileError(f"{key}: expected a table with mu (or median_s) and sigma, got {spec!r}")
        if "mu" in spec:
            mu = _number(spec["mu"], f"{key}.mu")
        elif "median_s" in spec:
            mu = math.log(_number(spec["median_s"], f"{key}.median_s", positive=True))
        else:
            raise HumanModelFileError(f"{key}: expected mu or median_s (and sigma)")
        if "sigma" not in spec:
            raise HumanModelFileError(f"{key}: expected sigma (the standard deviation of log D)")
        out[a] = LognormalDuration(mu, _number(spec["sigma"], f"{key}.sigma", positive=True))
    return out


def _actions(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or len(value) < 2 or not all(isinstance(a, str) and a for a in value) \
            or len(set(value)) != len(value):
        raise HumanModelFileError(f"{where}: expected a list of at least two distinct action names, got {value!r}")
    return tuple(value)


def _from_toml(doc: Mapping, source: str) -> PopulationModel:
    pop = doc.get("population")
    if not isinstance(pop, Mapping):
        raise HumanModelFileError(f"{source}: expected a [population] table (actions, mean and concentration, or alpha)")
    unknown = [k for k in doc if k not in ("population", "durations")]
    if unknown:
        raise HumanModelFileError(f"{source}: unknown table {unknown[0]!r}; expected [population] and [durations]")
    actions = _actions(pop.get("actions", ["g", "w", "b"]), f"{source}: population.actions")
    if "alpha" in pop:
        if "mean" in pop or "concentration" in pop:
            raise HumanModelFileError(f"{source}: population: give alpha, or mean and concentration, not both")
        alpha = _per_action(pop["alpha"], actions, f"{source}: population.alpha", positive=True)
    else:
        if "mean" not in pop or "concentration" not in pop:
            raise HumanModelFileError(f"{source}: population: expected alpha, or mean and concentration")
        mean = _per_action(pop["mean"], actions, f"{source}: population.mean", positive=True)
        if abs(mean.sum() - 1.0) > 1e-9:
            raise HumanModelFileError(f"{source}: population.mean: expected probabilities that sum to 1, got sum {mean.sum():g}")
        alpha = mean * _number(pop["concentration"], f"{source}: population.concentration", positive=True)
    extra = [k for k in pop if k not in ("actions", "alpha", "mean", "concentration", "human", "task")]
    if extra:
        raise HumanModelFileError(f"{source}: population.{extra[0]}: unknown key")
    return PopulationModel(actions, alpha[None, :], _durations(doc.get("durations"), actions, f"{source}: durations"),
                           human=str(pop.get("human", "human")), task=pop.get("task"), source={"kind": "population", "path": source},
                           path=source)


def _from_json(doc: Mapping, source: str) -> PopulationModel:
    if doc.get("format") != FORMAT:
        raise HumanModelFileError(f"{source}: expected a human-model file (\"format\": \"{FORMAT}\"), got format {doc.get('format')!r}")
    if doc.get("version") != VERSION:
        raise HumanModelFileError(f"{source}: human-model file version {doc.get('version')!r}; this hrcopt reads version {VERSION}")
    actions = _actions(doc.get("actions"), f"{source}: actions")
    pop = doc.get("population")
    if not isinstance(pop, Mapping) or "alpha_draws" not in pop:
        raise HumanModelFileError(f"{source}: population: expected alpha_draws")
    rows = pop["alpha_draws"]
    if not isinstance(rows, list) or not rows:
        raise HumanModelFileError(f"{source}: population.alpha_draws: expected a list of draws")
    draws = np.array([_per_action(r, actions, f"{source}: population.alpha_draws[{k}]", positive=True) for k, r in enumerate(rows)])
    participants = []
    for k, p in enumerate(doc.get("participants", [])):
        where = f"{source}: participants[{k}]"
        try:
            participants.append(ParticipantPosterior(
                str(p["id"]), tuple(int(p["counts"][a]) for a in actions), tuple(float(p["mean"][a]) for a in actions),
                tuple(float(p["lower"][a]) for a in actions), tuple(float(p["upper"][a]) for a in actions)))
        except (KeyError, TypeError, ValueError) as exc:
            raise HumanModelFileError(f"{where}: expected id, counts, mean, lower, upper per action ({exc})") from None
    return PopulationModel(actions, draws, _durations(doc.get("durations") or None, actions, f"{source}: durations"),
                           tuple(participants), str(doc.get("human", "human")), doc.get("task"), doc.get("study", {}) or {},
                           doc.get("source", {}) or {}, float(doc.get("level", 0.9)), source)


def load_human_model(path: str | Path) -> PopulationModel:
    """Read a human-model file: the JSON that ``hrcopt study fit`` writes, or a population
    written by hand in TOML (see the module docstring)."""
    p = Path(path)
    source = str(path)
    text = read_text(p, HumanModelFileError, "no such human-model file (write one with 'hrcopt study fit --db FILE --out DIR')",
                     "JSON or TOML")
    if text.lstrip().startswith("{"):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise HumanModelFileError(f"{source}: not valid JSON: {exc}") from None
        return _from_json(doc, source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HumanModelFileError(" ".join(f"{source}: not a valid human-model file (neither JSON nor TOML): {exc}".split())) from None
    return _from_toml(doc, source)


def behaviour_probabilities(path: str | Path, actions: Sequence[str], base: str | Path | None = None) -> dict[str, float]:
    """The population mean of the human-model file ``path`` (relative to ``base``, a scenario
    file's folder, when given) on ``actions``: what a scenario file's ``[behaviour]`` gets
    when it names a file instead of listing probabilities."""
    p = Path(path)
    if base is not None and not p.is_absolute():
        p = Path(base) / p
    model = load_human_model(p)
    if tuple(actions) != model.actions:
        raise HumanModelFileError(f"{path}: the human model is over the actions {', '.join(model.actions)}; "
                                  f"the agent has {', '.join(actions)}")
    return model.probabilities
