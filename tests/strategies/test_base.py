"""The solutions a strategy memoises on a tree (shared by the whole process) are its own: keyed
by the strategy's value, not its name."""

from __future__ import annotations

from dataclasses import dataclass

from hrcopt.core import ActionProfile, UtilityFunction
from hrcopt.core.decision import Solution
from hrcopt.methods import ExtensiveForm
from hrcopt.metrics import C2
from hrcopt.strategies import Stackelberg, SubgamePerfect
from hrcopt.strategies.base import memoised, subgame_node
from hrcopt.tasks.assembly import AssemblyTask, Durations


@dataclass(frozen=True)
class Pick:
    """A user's strategy: the acting agent takes its action of the given ``rank`` by its own
    utility (0 its best, -1 its worst), one level deep."""

    rank: int = 0
    name = "pick"

    def solve(self, game, given=None):  # noqa: ANN001, ANN201
        arrays = game.arrays
        node = subgame_node(arrays, given)
        return memoised(arrays, self, node, lambda: self._solve(game, arrays, node))

    def _solve(self, game, arrays, node):  # noqa: ANN001, ANN202
        agent = arrays.agent[node]
        kids = [arrays.first[node] + k for k in range(len(arrays.actions[node]))]
        ranked = sorted(kids, key=lambda n: -arrays.utilities[n][agent])
        leaf = ranked[self.rank]
        return Solution(self.name, ActionProfile(game.agents, arrays.history[leaf]), arrays.utilities[leaf])


class WorstSpe(Pick):
    """A user's strategy that happens to be called like the library's subgame-perfect one."""

    name = "spe"


def tree():  # noqa: ANN201
    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    return ExtensiveForm().build(iteration, C2, UtilityFunction())  # shared by every caller (cached)


def test_two_strategies_of_one_name_with_other_parameters_answer_differently():
    best, worst = Pick(0).solve(tree(), {"human": "g"}), Pick(-1).solve(tree(), {"human": "g"})
    assert best.profile["robot"] == "w" and worst.profile["robot"] == "c"  # C2: wait best, removing a good cube worst
    assert Pick(0).solve(tree(), {"human": "g"}) is best  # memoised per value: an equal strategy shares it


def test_a_users_strategy_named_spe_does_not_answer_for_the_librarys():
    assert WorstSpe(-1).solve(tree(), {"human": "g"}).profile["robot"] == "c"
    spe = SubgamePerfect().solve(tree(), {"human": "g"})
    assert spe == SubgamePerfect().solve_readable(tree(), {"human": "g"})
    assert spe.profile["robot"] == "w"


def test_strategies_are_values():
    assert SubgamePerfect() is SubgamePerfect()  # no parameters: one object
    assert Stackelberg("human") == Stackelberg("human") != Stackelberg("robot")
    assert hash(Stackelberg("human")) == hash(Stackelberg("human"))


class Worst(Pick):
    """A strategy class without parameters: its worst action (registered under 'pick')."""

    def __init__(self) -> None:
        object.__setattr__(self, "rank", -1)


def test_a_strategy_re_registered_under_its_name_gives_the_new_ones_answer():
    from hrcopt import decision_function
    from hrcopt.strategies import STRATEGIES, register_strategy

    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    register_strategy("pick", Pick)
    try:
        assert decision_function("pief", "pick").decide(iteration, C2, {"human": "g"}).profile["robot"] == "w"
        register_strategy("pick", Worst, replace=True)
        assert decision_function("pief", "pick").decide(iteration, C2, {"human": "g"}).profile["robot"] == "c"
    finally:
        STRATEGIES.unregister("pick")
