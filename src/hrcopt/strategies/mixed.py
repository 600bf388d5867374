"""Mixed-strategy Nash equilibria of two-agent normal-form games by support enumeration
(simultaneous moves, Sec. 3; Nash equilibrium of Sec. 4.2 extended to mixed strategies).

A mixed profile (x, y) of the bimatrix game (A, B) is a Nash equilibrium iff each mixture is a
best response to the other (Eq. 9 over mixtures): every pure strategy in the support of x earns
agent 1 the maximal payoff against y, and likewise for y. Support enumeration (Shoham and
Leyton-Brown 2008, Sec. 4.2.1) tries every pair of supports (I, J) of equal size k and solves
the indifference conditions

    sum_{j in J} A[i, j] y_j = v  (i in I),   sum_{j in J} y_j = 1,
    sum_{i in I} B[i, j] x_i = u  (j in J),   sum_{i in I} x_i = 1,

keeping the solutions with x, y >= 0 for which no pure strategy outside the supports does
better (A y <= v, x^T B <= u).

Why support enumeration and not Lemke-Howson: it is exact and returns *every* equilibrium of
a nondegenerate game (Lemke-Howson returns one per starting label and may miss some), which is
what a cross-check against nashpy and Gambit needs and what a user choosing among equilibria
wants; its cost is exponential in the number of actions, irrelevant for the few actions of an
iteration (the guard :data:`MAX_SUPPORT_PAIRS` says so clearly when a game is too large). In a
degenerate game (ties, such as the zero utility of every wait in the assembly task) the set of
equilibria may be infinite: equal-size supports then find its pure equilibria (always all of
them, they are checked directly too) and some extreme mixed ones, not necessarily all.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hrcopt.core.memo import Singleton
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import GameTree
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form
from hrcopt.strategies.nash import pure_nash_cells

TOL = 1e-9
MAX_SUPPORT_PAIRS = 2_000_000


@dataclass(frozen=True)
class MixedEquilibrium:
    """One equilibrium: ``probabilities[i][s]`` is the probability agent i plays its strategy
    ``labels[i][s]``; ``utilities`` the expected utility of each agent."""

    agents: tuple[str, ...]
    labels: tuple[tuple[str, ...], ...]
    probabilities: tuple[tuple[float, ...], ...]
    utilities: tuple[float, ...]

    @property
    def is_pure(self) -> bool:
        return all(max(p) > 1 - TOL for p in self.probabilities)

    def support(self, agent: int) -> tuple[str, ...]:
        return tuple(l for l, p in zip(self.labels[agent], self.probabilities[agent]) if p > TOL)

    def rows(self) -> list[tuple[str, tuple[str, ...], tuple[float, ...]]]:
        return list(zip(self.agents, self.labels, self.probabilities))

    def sample(self, rng: np.random.Generator) -> tuple[str, ...]:
        """Draw one pure profile (an action per agent) from the mixture, with the given generator."""
        return tuple(l[int(rng.choice(len(l), p=np.asarray(p) / sum(p)))] for l, p in zip(self.labels, self.probabilities))


@dataclass(frozen=True)
class MixedSolution(Solution):
    """A Solution with every equilibrium found, pure and mixed, in ``mixed``. ``profile`` is
    the first pure equilibrium when there is one (None if every equilibrium is mixed: the
    outcome is then a lottery, drawn with :meth:`MixedEquilibrium.sample`)."""

    mixed: tuple[MixedEquilibrium, ...] = ()


def _indifference(payoff: np.ndarray) -> np.ndarray | None:
    """The mixture over the columns of ``payoff`` (k x k) that makes every row earn the same,
    with the probabilities summing to 1; None if the system is singular."""
    k = payoff.shape[0]
    system = np.zeros((k + 1, k + 1))
    system[:k, :k] = payoff
    system[:k, k] = -1.0
    system[k, :k] = 1.0
    rhs = np.zeros(k + 1)
    rhs[k] = 1.0
    if abs(np.linalg.det(system)) < 1e-12:
        return None
    return np.linalg.solve(system, rhs)[:k]


def support_enumeration(A: np.ndarray, B: np.ndarray, tol: float = TOL) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every Nash equilibrium (x, y) of the bimatrix game (A, B) with supports of equal size,
    in the order of increasing support size, then of the supports' indices. For a
    nondegenerate game this is every Nash equilibrium."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.ndim != 2 or A.shape != B.shape or 0 in A.shape:
        raise InvalidGameError(f"support enumeration needs two payoff matrices of the same non-empty shape, got {A.shape} and {B.shape}")
    m, n = A.shape
    pairs = sum(math.comb(m, k) * math.comb(n, k) for k in range(1, min(m, n) + 1))
    if pairs > MAX_SUPPORT_PAIRS:
        raise InvalidGameError(
            f"a {m} x {n} game has {pairs} support pairs (more than {MAX_SUPPORT_PAIRS}); "
            "use the pure 'nash' strategy or fewer actions"
        )
    found: list[tuple[np.ndarray, np.ndarray]] = []
    for k in range(1, min(m, n) + 1):
        for rows in itertools.combinations(range(m), k):
            for cols in itertools.combinations(range(n), k):
                I, J = list(rows), list(cols)
                y_s = _indifference(A[np.ix_(I, J)])
                x_s = _indifference(B[np.ix_(I, J)].T)
                if y_s is None or x_s is None or np.any(y_s < -tol) or np.any(x_s < -tol):
                    continue
                x = np.zeros(m)
                y = np.zeros(n)
                x[I] = np.clip(x_s, 0, None)
                y[J] = np.clip(y_s, 0, None)
                x /= x.sum()
                y /= y.sum()
                row_values = A @ y
                col_values = x @ B
                if row_values.max() <= row_values[I].min() + tol and col_values.max() <= col_values[J].min() + tol:
                    if not any(np.allclose(x, fx, atol=1e-7) and np.allclose(y, fy, atol=1e-7) for fx, fy in found):
                        found.append((x, y))
    return found


class MixedNash(Singleton):
    """Every Nash equilibrium in mixed strategies of a two-agent game (support enumeration);
    with more agents, or a tree, on its (induced) normal form. The pure equilibria come first
    (as in :class:`~hrcopt.strategies.nash.PureNash`), then the mixed ones."""

    name = "mixed-nash"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> MixedSolution:
        nf = as_normal_form(game, given)
        labels = tuple(tuple(str(s) for s in strategies) for strategies in nf.strategies)
        free = [i for i, n in enumerate(nf.shape) if n > 1]
        if len(free) > 2:
            raise InvalidGameError(
                f"mixed equilibria are computed for two agents with a choice; this game has {len(free)} "
                f"({', '.join(nf.agents[i] for i in free)}): use the pure 'nash' strategy"
            )
        equilibria = [self._pure(nf, labels, cell) for cell in pure_nash_cells(nf)]
        if len(free) == 2:
            i, j = free
            fixed = tuple(slice(None) if k in free else 0 for k in range(len(nf.shape)))
            A = nf.payoffs[fixed + (i,)]
            B = nf.payoffs[fixed + (j,)]
            for x, y in support_enumeration(A, B):
                if np.count_nonzero(x > TOL) == 1 and np.count_nonzero(y > TOL) == 1:
                    continue  # a pure equilibrium, already listed
                probabilities = [tuple(1.0 for _ in range(n)) if n == 1 else () for n in nf.shape]
                probabilities[i] = tuple(float(p) for p in x)
                probabilities[j] = tuple(float(p) for p in y)
                utilities = tuple(float(x @ nf.payoffs[fixed + (a,)] @ y) for a in range(len(nf.agents)))
                equilibria.append(MixedEquilibrium(nf.agents, labels, tuple(probabilities), utilities))
        if not equilibria:
            raise InvalidGameError("support enumeration found no equilibrium (the game is degenerate); use the pure 'nash' strategy")
        pure_cells = pure_nash_cells(nf)
        profiles = tuple(dict.fromkeys(p for p in (nf.action_profile(c) for c in pure_cells) if p is not None))
        first = equilibria[0]
        profile: ActionProfile | None = nf.action_profile(pure_cells[0]) if pure_cells else None
        return MixedSolution(self.name, profile, first.utilities, profiles, {}, tuple(equilibria))

    @staticmethod
    def _pure(nf: NormalFormGame, labels: tuple[tuple[str, ...], ...], cell: tuple[int, ...]) -> MixedEquilibrium:
        probabilities = tuple(tuple(1.0 if s == c else 0.0 for s in range(n)) for c, n in zip(cell, nf.shape))
        return MixedEquilibrium(nf.agents, labels, probabilities, tuple(float(u) for u in nf.payoffs[cell]))


__all__ = ["MixedEquilibrium", "MixedNash", "MixedSolution", "support_enumeration"]
