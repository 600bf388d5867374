"""Human behaviour models: the protocol every task's human uses, and its fixed form.

A model gives, in a state of the task, the probability of each of a human agent's actions
(:meth:`HumanBehaviour.action_probabilities`). The simulation draws the human's action from
it (by inversion of one uniform number, so that two robots can be compared on the same
humans: the paired games of Sec. 5.4.4); the robot reads it for Eq. 15 and for planning.

:class:`ActionDistribution` is the i.i.d. human of any task: a probability per action name (a
scenario file's ``[behaviour]``; the assembly task's :class:`~hrcopt.tasks.assembly.HumanModel`
(I1, I2, I3) of Sec. 5.4.1 is one, made from the paper's two numbers).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from hrcopt.core.agents import Agent
from hrcopt.core.iteration import check_probabilities
from hrcopt.errors import InvalidProbabilityError, UnknownActionError


@runtime_checkable
class HumanBehaviour(Protocol):
    """A human's behaviour: the probability of each of ``agent``'s actions in ``state``."""

    def action_probabilities(self, state: Any, agent: Agent) -> Mapping[str, float]: ...


def _over_agent(probabilities: Mapping[str, float], agent: Agent, model: str) -> dict[str, float]:
    """The probabilities on the agent's actions, in its order (an action the model does not
    name has probability 0; a name the agent does not have is an error)."""
    unknown = [a for a in probabilities if a not in agent.action_names]
    if unknown:
        raise UnknownActionError(
            f"{model} gives a probability to {unknown[0]!r}, which {agent.kind} {agent.name!r} cannot do; "
            f"its actions are {', '.join(agent.action_names)}"
        )
    return {a: float(probabilities.get(a, 0.0)) for a in agent.action_names}


@dataclass(frozen=True)
class ActionDistribution:
    """An i.i.d. human for any task: ``probabilities`` maps action names to probabilities
    (each in [0, 1], summing to 1); the same every turn, whatever the state. Its hash is
    computed when asked (it hashes action names, which differ from one process to another: a
    hash kept in the object would be wrong in another process once pickled)."""

    probabilities: Mapping[str, float]

    def __post_init__(self) -> None:
        if not self.probabilities:
            raise InvalidProbabilityError("a human's action distribution needs at least one action")
        object.__setattr__(self, "probabilities", check_probabilities(self.probabilities, "human behaviour"))

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.probabilities.items())))

    @classmethod
    def complement(cls, probabilities: Sequence[float], actions: Sequence[str]) -> ActionDistribution:
        """The distribution over ``actions`` whose last probability is the complement of the
        others: each of the others as given, at most what the previous ones leave, and the last
        ``max(0, 1 - sum)`` (the form of a rounded estimate, :func:`hrcopt.humans.bayesian.rounded_key`)."""
        actions = tuple(actions)
        p = [float(x) for x in probabilities]
        if len(p) != len(actions) or not actions:
            raise InvalidProbabilityError(f"expected one probability per action of {actions}, got {len(p)}")
        head: list[float] = []
        for x in p[:-1]:
            head.append(min(x, 1.0 - sum(head)) if head else x)
        return cls(dict(zip(actions, [*head, max(0.0, 1.0 - sum(head))])))

    def action_probabilities(self, state: Any, agent: Agent) -> dict[str, float]:
        return _over_agent(self.probabilities, agent, "the human's action distribution")

    def labels(self) -> dict[str, float]:
        """The model as the columns of a result row: ``P(a)`` per action."""
        return {f"P({a})": p for a, p in self.probabilities.items()}


def inverse_draw(probabilities: Mapping[str, float], u: float) -> str:
    """The action whose cumulative-probability interval holds ``u`` in [0, 1) (inversion):
    the same ``u`` gives the same action to every robot, the paired games of Sec. 5.4.4."""
    total = 0.0
    last = None
    for action, p in probabilities.items():
        if p <= 0:
            continue
        total += p
        last = action
        if u < total:
            return action
    if last is None:
        raise InvalidProbabilityError(f"no action has a positive probability in {dict(probabilities)}")
    return last


def simplex_points(actions: Sequence[str], errors: Sequence[str] = (), step: float = 0.1) -> list[dict[str, float]]:
    """The grid of i.i.d. humans of Sec. 5.4.3 over any actions: every behaviour whose
    probabilities are multiples of ``step`` (summing to 1), the first action outermost (the
    authors' order: I1 outer, I2 inner), except those that give the ``errors`` (actions with
    G < 0) all the probability: a human who only errs never lets the task complete (the paper
    leaves out I1 = I2 = 0). For g, w, b in tenths: the paper's 65 models."""
    n = round(1.0 / step) if isinstance(step, (int, float)) and 0 < step <= 1 else 0
    if n < 1 or abs(n * step - 1.0) > 1e-9:
        raise InvalidProbabilityError(f"expected a step that divides 1 (0.1, 0.25, 0.5, ...), got {step!r}")
    if not actions:
        raise InvalidProbabilityError("expected a human with at least one action to sweep")
    points: list[dict[str, float]] = []

    def walk(prefix: list[int], left: int) -> None:
        if len(prefix) == len(actions) - 1:
            counts = [*prefix, left]
            if sum(c for a, c in zip(actions, counts) if a in errors) < n:
                points.append({a: round(c / n, 10) for a, c in zip(actions, counts)})
            return
        for c in range(left + 1):
            walk([*prefix, c], left - c)

    walk([], n)
    return points
