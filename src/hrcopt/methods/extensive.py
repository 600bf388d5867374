"""Perfect-information extensive form (PIEF, Sec. 4.1).

A game in PIEF is the tuple T = ({N}, {A}, {H}, {Z}, chi, rho, sigma, {U}): the agents, the
actions, the non-terminal choice nodes H, the terminal nodes Z, the action function chi
(the actions available at a node), the agent function rho (who acts at a node), the successor
function sigma (node x action -> node) and the utilities at the terminal nodes. This module
builds that tree for one iteration in which any number of agents act in sequence (Figure 4):
each agent's node has one arrow per feasible action; an agent whose behaviour is given as
probabilities (a stochastic human, Sec. 5.4.1) gets a chance node instead of a choice node.
A node is identified by its history, the tuple of actions taken from the root.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from hrcopt.core.profiles import UtilityProfile
from hrcopt.core.utility import Iteration, MetricSet, UtilityFunction
from hrcopt.errors import InvalidGameError, UnknownActionError

History = tuple[str, ...]


@dataclass(frozen=True)
class Terminal:
    """A terminal node z in Z: the utility of every agent for the branch ``history``."""

    history: History
    utilities: tuple[float, ...]


@dataclass(frozen=True)
class Decision:
    """A non-terminal node h in H: agent rho(h) chooses among chi(h); ``probabilities`` is set
    for a chance node (a stochastic agent), None for a choice node."""

    history: History
    agent: int
    actions: tuple[str, ...]
    children: tuple[Decision | Terminal, ...]
    probabilities: tuple[float, ...] | None = None

    @property
    def is_chance(self) -> bool:
        return self.probabilities is not None

    def child(self, action: str) -> Decision | Terminal:
        """sigma(h, a)."""
        try:
            return self.children[self.actions.index(action)]
        except ValueError:
            raise UnknownActionError(
                f"action {action!r} is not available at node {self.history or '(root)'}; expected one of {', '.join(self.actions)}"
            ) from None


Node = Decision | Terminal


@dataclass(frozen=True)
class GameTree:
    """The PIEF tree of an iteration: ``agents`` in order and the ``root`` node."""

    agents: tuple[str, ...]
    root: Node

    def nodes(self) -> Iterator[Node]:
        stack: list[Node] = [self.root]
        while stack:
            node = stack.pop()
            yield node
            if isinstance(node, Decision):
                stack.extend(reversed(node.children))

    @property
    def H(self) -> tuple[Decision, ...]:
        """The non-terminal nodes {H} (choice and chance nodes)."""
        return tuple(n for n in self.nodes() if isinstance(n, Decision))

    @property
    def Z(self) -> tuple[Terminal, ...]:
        """The terminal nodes {Z}."""
        return tuple(n for n in self.nodes() if isinstance(n, Terminal))

    def node(self, history: History) -> Node:
        node = self.root
        for action in history:
            if not isinstance(node, Decision):
                raise InvalidGameError(f"history {history} goes past a terminal node")
            node = node.child(action)
        return node

    def chi(self, history: History) -> tuple[str, ...]:
        """The action function chi: the actions available at the node."""
        node = self.node(history)
        return node.actions if isinstance(node, Decision) else ()

    def rho(self, history: History) -> str:
        """The agent function rho: the agent who acts at the node."""
        node = self.node(history)
        if not isinstance(node, Decision):
            raise InvalidGameError(f"node {history} is terminal: no agent acts there")
        return self.agents[node.agent]

    def sigma(self, history: History, action: str) -> Node:
        """The successor function sigma: the node reached by ``action`` at ``history``."""
        node = self.node(history)
        if not isinstance(node, Decision):
            raise InvalidGameError(f"node {history} is terminal: it has no successor")
        return node.child(action)


class ExtensiveForm:
    """Method M = PIEF: the iteration's agents act in sequence, in the iteration's order; the
    leaves carry the utility profile f_u gives for the metric set (Eq. 7)."""

    name = "pief"
    plans_ahead = False

    def build(self, iteration: Iteration, metrics: MetricSet, utility: UtilityFunction) -> GameTree:
        """The tree of the iteration with the utilities of ``metrics`` at its leaves."""
        return self.tree(iteration, utility.utility_profile(iteration, metrics))

    def tree(self, iteration: Iteration, utilities: UtilityProfile) -> GameTree:
        """The tree of the iteration with the given utility profile at its leaves (Figure 4)."""
        if iteration.order != "sequential":
            raise InvalidGameError(
                "the perfect-information extensive form needs agents acting in sequence; "
                f"this iteration is {iteration.order!r} (use the 'normal-form' method)"
            )

        def expand(history: History) -> Node:
            depth = len(history)
            if depth == len(iteration.agents):
                return Terminal(history, tuple(utilities[history]))
            agent = iteration.agents[depth]
            names = agent.action_names
            children = tuple(expand(history + (a,)) for a in names)
            behaviour = iteration.behaviour.get(agent.name)
            probabilities = tuple(behaviour.get(a, 0.0) for a in names) if behaviour else None
            return Decision(history, depth, names, children, probabilities)

        return GameTree(iteration.agent_names, expand(()))
