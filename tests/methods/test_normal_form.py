"""Simultaneous moves: the normal-form method with pure and mixed Nash equilibria (support
enumeration), checked against theory (best responses), against nashpy and against Gambit on
random games."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import InvalidGameError
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.scenario import load_scenario
from hrcopt.strategies import get_strategy
from hrcopt.strategies.mixed import MixedNash, support_enumeration

SHAPES = [(2, 2), (2, 3), (3, 2), (3, 3), (3, 4), (4, 4), (2, 5), (5, 3)]
N_RANDOM = 400  # random games cross-checked against each peer


def random_game(rng: np.random.Generator, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Continuous payoffs: nondegenerate with probability 1 (a finite, odd number of equilibria)."""
    return rng.normal(size=shape), rng.normal(size=shape)


def canonical(equilibria) -> list[tuple[float, ...]]:
    return sorted(tuple(np.round(np.concatenate([x, y]), 6)) for x, y in equilibria)


def is_equilibrium(A, B, x, y, tol=1e-8) -> bool:
    """Eq. 9 over mixtures: no pure deviation earns more than the mixture."""
    return (A @ y).max() <= x @ A @ y + tol and (x @ B).max() <= x @ B @ y + tol


def test_matching_pennies():
    A = np.array([[1.0, -1.0], [-1.0, 1.0]])
    (x, y), = support_enumeration(A, -A)
    assert np.allclose(x, 0.5) and np.allclose(y, 0.5)


def test_handover_scenario_has_two_pure_and_one_mixed_equilibrium():
    """The game of chicken of simultaneous_handover.toml (Eq. 12, t = 30): pure (take, hold),
    (hold, take) and the mixed one where each takes with probability 1/2 (utilities 0)."""
    scenario = load_scenario("simultaneous_handover")
    (_, solution), = scenario.decisions()
    assert solution.profile.as_dict() == {"human": "take", "robot": "hold"}
    assert [p.as_dict() for p in solution.alternatives] == [{"human": "take", "robot": "hold"}, {"human": "hold", "robot": "take"}]
    assert len(solution.mixed) == 3
    mixed = [e for e in solution.mixed if not e.is_pure]
    assert len(mixed) == 1
    assert np.allclose(mixed[0].probabilities, 0.5)
    assert mixed[0].utilities == pytest.approx((0.0, 0.0))
    pure_utilities = sorted(e.utilities for e in solution.mixed if e.is_pure)
    assert pure_utilities == [(0.0, 1.5), (3.0, 0.0)]
    # the pure strategy agrees on the pure equilibria
    pure = scenario.decision_function().strategy.__class__  # mixed-nash
    assert pure is MixedNash
    nash = get_strategy("nash").solve(scenario.decision_function().game(scenario.iteration(), scenario.metric_set()))
    assert set(nash.alternatives) == set(solution.alternatives)


def test_sample_uses_the_generator():
    scenario = load_scenario("simultaneous_handover")
    (_, solution), = scenario.decisions()
    mixed = next(e for e in solution.mixed if not e.is_pure)
    draws = [mixed.sample(np.random.default_rng(7)) for _ in range(3)]
    assert draws[0] == draws[1] == draws[2]
    counts = {}
    rng = np.random.default_rng(0)
    for _ in range(2000):
        h, _ = mixed.sample(rng)
        counts[h] = counts.get(h, 0) + 1
    assert abs(counts["take"] / 2000 - 0.5) < 0.05


def test_more_than_two_choosing_agents_is_refused():
    payoffs = np.random.default_rng(0).normal(size=(2, 2, 2, 3))
    game = NormalFormGame(("a", "b", "c"), (("x", "y"),) * 3, payoffs)
    with pytest.raises(InvalidGameError, match="two agents"):
        MixedNash().solve(game)
    # with one agent held to an observed action, two agents choose: it works
    solution = MixedNash().solve(game, {"a": "x"})
    assert solution.mixed


def test_too_large_is_refused():
    A = np.zeros((30, 30))
    with pytest.raises(InvalidGameError, match="support pairs"):
        support_enumeration(A, A)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(SHAPES), st.integers(0, 2**32 - 1))
def test_every_equilibrium_is_a_mutual_best_response(shape, seed):
    A, B = random_game(np.random.default_rng(seed), shape)
    equilibria = support_enumeration(A, B)
    assert len(equilibria) % 2 == 1  # Wilson's oddness theorem (nondegenerate games)
    for x, y in equilibria:
        assert x.sum() == pytest.approx(1) and y.sum() == pytest.approx(1)
        assert is_equilibrium(A, B, x, y)


def test_equals_nashpy_on_random_games():
    """nashpy's support enumeration accepts an equilibrium only when the best payoff off the
    support equals the best on it *exactly* (``==`` on floats, nashpy 0.0.43 ``is_ne``), so on
    some random games it drops a genuine equilibrium (it then warns of an even number). On every
    game nashpy's equilibria are ours; where they differ, ours are still mutual best responses
    and their number is odd (Wilson), as a nondegenerate game's must be, and Gambit agrees
    (test below)."""
    nashpy = pytest.importorskip("nashpy")
    rng = np.random.default_rng(20210601)
    equal = 0
    for k in range(N_RANDOM):
        A, B = random_game(rng, SHAPES[k % len(SHAPES)])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            theirs = canonical(nashpy.Game(A, B).support_enumeration(tol=1e-9))
        ours_raw = support_enumeration(A, B)
        ours = canonical(ours_raw)
        assert set(theirs) <= set(ours), (A, B)
        if ours == theirs:
            equal += 1
        else:
            assert len(ours) % 2 == 1
            assert all(is_equilibrium(A, B, x, y) for x, y in ours_raw)
    assert equal >= 0.8 * N_RANDOM


def test_equals_nashpy_on_games_with_exact_payoffs():
    """2 x 2 games whose payoffs are the distinct even numbers 0, 2, 4, 6 (no ties: the game is
    nondegenerate) keep float arithmetic exact enough for nashpy's ``==``: the sets must be equal."""
    nashpy = pytest.importorskip("nashpy")
    rng = np.random.default_rng(5)
    compared = 0
    for k in range(N_RANDOM):
        A = rng.permutation(np.arange(4.0)).reshape(2, 2) * 2.0
        B = rng.permutation(np.arange(4.0)).reshape(2, 2) * 2.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            theirs = canonical(nashpy.Game(A, B).support_enumeration())
        assert canonical(support_enumeration(A, B)) == theirs, (A, B)
        compared += 1
    assert compared == N_RANDOM


def test_equals_gambit_on_random_games():
    gbt = pytest.importorskip("pygambit", reason="pygambit (Gambit's Python API) is the Gambit cross-check")
    rng = np.random.default_rng(16)
    for k in range(N_RANDOM):
        shape = SHAPES[k % len(SHAPES)]
        # integer payoffs so that Gambit can work in exact rational arithmetic
        A = rng.integers(-50, 51, size=shape).astype(float)
        B = rng.integers(-50, 51, size=shape).astype(float)
        ours = support_enumeration(A, B)
        game = gbt.Game.from_arrays(A.astype(int).tolist(), B.astype(int).tolist())
        result = gbt.nash.enummixed_solve(game, rational=True)
        theirs = [
            tuple(np.array([float(eq[s]) for s in p.strategies]) for p in game.players) for eq in result.equilibria
        ]
        if _nondegenerate(A, B):
            assert canonical(ours) == canonical(theirs), (A, B)
        else:  # ties: Gambit lists every extreme equilibrium; ours are among them
            assert set(canonical(ours)) <= set(canonical(theirs))


def test_equals_gambit_on_the_random_float_games():
    """The same random continuous games as the nashpy check: Gambit's enummixed (floating
    point) finds exactly our equilibria, including those nashpy drops."""
    gbt = pytest.importorskip("pygambit", reason="pygambit (Gambit's Python API) is the Gambit cross-check")
    rng = np.random.default_rng(20210601)
    for k in range(N_RANDOM):
        A, B = random_game(rng, SHAPES[k % len(SHAPES)])
        game = gbt.Game.from_arrays(A, B)
        result = gbt.nash.enummixed_solve(game, rational=False)
        theirs = [tuple(np.array([float(eq[s]) for s in p.strategies]) for p in game.players) for eq in result.equilibria]
        assert canonical(support_enumeration(A, B)) == canonical(theirs), (A, B)


def _nondegenerate(A: np.ndarray, B: np.ndarray) -> bool:
    """No pure strategy has two pure best responses (a cheap, sufficient check for the ties of
    integer payoffs; random integer games that pass it are compared for equality)."""
    return all(len(set(col)) == len(col) for col in A.T) and all(len(set(row)) == len(row) for row in B) and \
        len(support_enumeration(A, B)) % 2 == 1


def test_mixed_nash_on_the_assembly_tree_contains_the_pure_equilibria():
    scenario = load_scenario("assembly_c1")
    game = scenario.decision_function().game(scenario.iteration(), scenario.metric_set())
    solution = MixedNash().solve(game, {"human": "b"})
    assert solution.profile["robot"] == "c"
