"""Export of an iteration's PIEF tree (Sec. 4.1) to Gambit's extensive-form file format
(``.efg``, version 2), and a reader for the same format.

The tree T = ({N}, {A}, {H}, {Z}, chi, rho, sigma, {U}) maps onto the file directly: every
choice node h in H is a personal node (``p``) of player rho(h) with its own information set
(perfect information: one node per set) whose actions are chi(h); a stochastic agent's node
is a chance node (``c``) with its action probabilities; every terminal node z in Z is a
terminal node (``t``) with its own outcome holding the utilities U of every agent. Nodes are
written in depth-first order, children in chi's order, which is what sigma means in the file.
Information sets are labelled by the node's history (``"g"``, ``"g/w"``; the root is
``"(root)"``) so that an equilibrium Gambit computes can be read back onto our nodes; a
decision or chance node is named ``AGENT:HISTORY`` (a stochastic agent's chance node keeps its
owner that way).

Numbers are written exactly: integers as integers, other floats by their shortest ``repr``
(Gambit reads decimals), or as an exact fraction when ``repr`` would use an exponent.

``read_efg`` parses a file of this format (the subset with perfect information, as written
here, plus chance nodes) back into a :class:`~hrcopt.methods.extensive.GameTree`.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path

from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import Decision, GameTree, History, Node, Terminal

ROOT_LABEL = "(root)"


def infoset_label(history: History) -> str:
    """The label of the information set of the node reached by ``history``."""
    return "/".join(history) if history else ROOT_LABEL


def node_name(agent: str, history: History) -> str:
    """A decision or chance node's name: whose node it is and where (unique, as Gambit wants)."""
    return f"{agent}:{infoset_label(history)}"


def _quote(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def efg_number(value: float) -> str:
    """A number as Gambit reads it, exactly: ``4``, ``1.3333333333333333``, ``1/1048576``."""
    x = float(value)
    if not math.isfinite(x):
        raise InvalidGameError(f"a Gambit payoff must be a finite number, got {value!r}")
    if x == int(x) and abs(x) < 2**53:
        return str(int(x))
    text = repr(x)
    if "e" in text or "E" in text:
        f = Fraction(x)
        return f"{f.numerator}/{f.denominator}"
    return text


def chance_fractions(probabilities: tuple[float, ...]) -> list[Fraction]:
    """Chance probabilities as exact fractions that sum to exactly 1 (Gambit checks it): each
    one the decimal its ``repr`` shows, the last one the remainder."""
    fractions = [Fraction(repr(float(p))) for p in probabilities]
    rest = 1 - sum(fractions[:-1])
    if rest < 0 or abs(float(rest) - float(probabilities[-1])) > 1e-9:
        raise InvalidGameError(f"chance probabilities {probabilities} do not sum to 1")
    fractions[-1] = rest
    return fractions


def _fraction(f: Fraction) -> str:
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"


def chance_numbers(probabilities: tuple[float, ...], exact: bool = True) -> list[str]:
    """Chance probabilities as written in a file: exact fractions summing to exactly 1
    (:func:`chance_fractions`, what Gambit checks), or, with ``exact=False``, decimals (what
    OpenSpiel's reader takes: it parses a fraction's terms as 64-bit integers)."""
    if exact:
        return [_fraction(f) for f in chance_fractions(probabilities)]
    return [repr(float(p)) for p in probabilities]


def to_efg(tree: GameTree, title: str = "hrcopt iteration", comment: str = "", exact: bool = True) -> str:
    """The ``.efg`` text of a PIEF tree (any number of agents, chance nodes for stochastic
    agents). Gambit numbers players from 1 in the order of ``tree.agents``. ``exact``: chance
    probabilities as fractions (Gambit) or decimals (OpenSpiel), see :func:`chance_numbers`."""
    if not isinstance(tree, GameTree):
        raise InvalidGameError(f"to_efg expects a GameTree (method 'pief'), got {type(tree).__name__}")
    players = " ".join(_quote(a) for a in tree.agents)
    lines = [f"EFG 2 R {_quote(title)} {{ {players} }}", _quote(comment), ""]
    infosets = [0] * len(tree.agents)
    chance_sets = 0
    outcomes = 0

    def walk(node: Node) -> None:
        nonlocal chance_sets, outcomes
        if isinstance(node, Terminal):
            outcomes += 1
            payoffs = ", ".join(efg_number(u) for u in node.utilities)
            lines.append(f't "" {outcomes} {_quote(infoset_label(node.history))} {{ {payoffs} }}')
            return
        assert isinstance(node, Decision)
        label = _quote(infoset_label(node.history))
        agent = _quote(node_name(tree.agents[node.agent], node.history))
        if node.is_chance:
            assert node.probabilities is not None
            chance_sets += 1
            branches = " ".join(f"{_quote(a)} {p}" for a, p in zip(node.actions, chance_numbers(node.probabilities, exact)))
            lines.append(f'c {agent} {chance_sets} {label} {{ {branches} }} 0')
        else:
            infosets[node.agent] += 1
            actions = " ".join(_quote(a) for a in node.actions)
            lines.append(f'p {agent} {node.agent + 1} {infosets[node.agent]} {label} {{ {actions} }} 0')
        for child in node.children:
            walk(child)

    walk(tree.root)
    return "\n".join(lines) + "\n"


def write_efg(tree: GameTree, path: str | Path, title: str = "hrcopt iteration", comment: str = "") -> Path:
    """Write :func:`to_efg` to ``path``."""
    p = Path(path)
    p.write_text(to_efg(tree, title, comment), encoding="utf-8")
    return p


_TOKEN = re.compile(r'"((?:[^"\\]|\\.)*)"|([{}])|([^\s{}",]+)|(,)|(\s+)', re.S)


def _tokens(text: str) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise InvalidGameError(f"efg: unexpected character {text[pos]!r} at offset {pos}")
        pos = m.end()
        if m.group(1) is not None:
            out.append(("str", re.sub(r"\\(.)", r"\1", m.group(1))))
        elif m.group(2):
            out.append((m.group(2), m.group(2)))
        elif m.group(3):
            out.append(("word", m.group(3)))
    return out


def _number(token: tuple[str, str]) -> float:
    kind, text = token
    if kind != "word":
        raise InvalidGameError(f"efg: expected a number, got {text!r}")
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise InvalidGameError(f"efg: expected a number, got {text!r}") from None


def read_efg(text: str) -> GameTree:
    """Parse ``.efg`` text (perfect information, as :func:`to_efg` writes it) into a GameTree."""
    toks = _tokens(text)
    k = 0

    def take(kind: str | None = None) -> tuple[str, str]:
        nonlocal k
        if k >= len(toks):
            raise InvalidGameError("efg: unexpected end of file")
        tok = toks[k]
        if kind is not None and tok[0] != kind:
            raise InvalidGameError(f"efg: expected {kind}, got {tok[1]!r}")
        k += 1
        return tok

    if take("word")[1] != "EFG" or take("word")[1] != "2" or take("word")[1] not in ("R", "D"):
        raise InvalidGameError("efg: expected the header 'EFG 2 R'")
    take("str")
    take("{")
    players: list[str] = []
    while toks[k][0] == "str":
        players.append(take("str")[1])
    take("}")
    if k < len(toks) and toks[k][0] == "str":
        take("str")  # comment

    def braced_strings() -> list[str]:
        take("{")
        items = []
        while toks[k][0] != "}":
            items.append(take("str")[1])
        take("}")
        return items

    def node(history: History) -> Node:
        kind = take("word")[1]
        name = take("str")[1]  # the agent's name for decision and chance nodes
        if kind == "t":
            take("word")  # outcome number
            take("str")
            take("{")
            payoffs = []
            while toks[k][0] != "}":
                payoffs.append(_number(take()))
            take("}")
            if len(payoffs) != len(players):
                raise InvalidGameError(f"efg: terminal node {infoset_label(history)} has {len(payoffs)} payoffs for {len(players)} players")
            return Terminal(history, tuple(payoffs))
        if kind == "c":
            take("word")
            take("str")
            take("{")
            actions, probabilities = [], []
            while toks[k][0] != "}":
                actions.append(take("str")[1])
                probabilities.append(_number(take()))
            take("}")
            take("word")
            children = tuple(node(history + (a,)) for a in actions)
            owners = [i for i, a in enumerate(players) if node_name(a, history) == name]
            if not owners:
                raise InvalidGameError(f"efg: chance node {infoset_label(history)} is named {name!r}, expected 'AGENT:{infoset_label(history)}'")
            agent = owners[0]
            return Decision(history, agent, tuple(actions), children, tuple(probabilities))
        if kind == "p":
            player = int(take("word")[1]) - 1
            take("word")
            take("str")
            actions = braced_strings()
            take("word")
            children = tuple(node(history + (a,)) for a in actions)
            return Decision(history, player, tuple(actions), children)
        raise InvalidGameError(f"efg: unknown node type {kind!r}")

    root = node(())
    return GameTree(tuple(players), root)


def task_tree_efg(tree, p, cost, terminal=None, title: str = "hrcopt task tree", exact: bool = True) -> str:  # noqa: ANN001
    """The ``.efg`` text of a whole-task tree (:class:`~hrcopt.methods.task_tree.TaskTree`):
    the task's robots are the players (numbered in the task's order), its humans chance nodes
    with the probabilities ``p``, and a terminal node's payoff, the same for every player, is
    minus the cost along its path (:meth:`TaskTree.path_costs`: the iterations' costs and the
    terminal value), so that maximising the payoff is minimising the cost. Nodes are written
    depth first; information sets are numbered per player, one per node (perfect information);
    ``exact`` as in :func:`to_efg`."""
    from hrcopt.methods.tabular import CHANCE, LEAF

    table = tree.table
    robots = [i for i, a in enumerate(table.task.agents) if a.kind != "human"]
    if not robots:
        raise InvalidGameError("the task has no robot: the tree has no player")
    player = {i: k + 1 for k, i in enumerate(robots)}
    names = [table.task.agents[i].name for i in robots]
    payoff = -tree.path_costs(cost, terminal)
    kind, node, first, count = tree.kind, tree.node, tree.first, tree.count
    lines = [f"EFG 2 R {_quote(title)} {{ {' '.join(_quote(n) for n in names)} }}", '""', ""]
    chance_rows: dict[int, str] = {}
    infosets = {k: 0 for k in player.values()}
    chance_sets = outcomes = 0
    stack = [0]
    while stack:
        x = stack.pop()
        if kind[x] == LEAF:
            outcomes += 1
            value = efg_number(payoff[x])
            lines.append(f't "" {outcomes} "" {{ {", ".join([value] * len(names))} }}')
            continue
        n = int(node[x])
        actions = table.legal[n]
        if kind[x] == CHANCE:
            row = chance_rows.get(n)
            if row is None:
                numbers = chance_numbers(tuple(float(p[n, k]) for k in range(len(actions))), exact)
                row = chance_rows[n] = " ".join(f"{_quote(a)} {x}" for a, x in zip(actions, numbers))
            chance_sets += 1
            lines.append(f'c "" {chance_sets} "" {{ {row} }} 0')
        else:
            who = player[int(table.agent[n])]
            infosets[who] += 1
            lines.append(f'p "" {who} {infosets[who]} "" {{ {" ".join(_quote(a) for a in actions)} }} 0')
        f = int(first[x])
        stack.extend(range(f + int(count[x]) - 1, f - 1, -1))
    return "\n".join(lines) + "\n"


__all__ = ["chance_numbers", "efg_number", "infoset_label", "read_efg", "task_tree_efg", "to_efg", "write_efg"]
