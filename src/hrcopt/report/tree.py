"""Drawings of a PIEF tree (Figure 4): text, Graphviz dot and JSON. Utilities are shown at
the leaves; the arrows of the strategy's plan (the equilibrium path) are marked."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hrcopt.methods.extensive import Decision, GameTree, History, Node, Terminal


def _fmt(values: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in values) + ")"


def tree_text(tree: GameTree, plan: Mapping[History, str], labels: Mapping[str, Mapping[str, str]] | None = None) -> str:
    """An indented drawing; ``*`` marks the action the plan takes at each choice node."""
    lines: list[str] = []

    def walk(node: Node, indent: str) -> None:
        if isinstance(node, Terminal):
            return
        agent = tree.agents[node.agent]
        for k, (action, child) in enumerate(zip(node.actions, node.children)):
            mark = "*" if plan.get(node.history) == action else " "
            name = (labels or {}).get(agent, {}).get(action, action)
            prob = f" p={node.probabilities[k]:.2f}" if node.probabilities is not None else ""
            leaf = f"  -> {_fmt(child.utilities)}" if isinstance(child, Terminal) else ""
            lines.append(f"{indent}{mark} {agent}: {name}{prob}{leaf}")
            walk(child, indent + "    ")

    lines.append("utilities at the leaves: (" + ", ".join(tree.agents) + "); * = equilibrium choice")
    walk(tree.root, "")
    return "\n".join(lines)


def tree_dot(tree: GameTree, plan: Mapping[History, str]) -> str:
    """Graphviz: squares for choice nodes, diamonds for chance nodes, ellipses for leaves
    (the shapes of Figure 4); the plan's arrows are bold."""
    out = ["digraph PIEF {", "  node [fontname=Helvetica];"]

    def ident(history: History) -> str:
        return "n_" + ("_".join(history) or "root")

    def walk(node: Node) -> None:
        if isinstance(node, Terminal):
            out.append(f'  {ident(node.history)} [shape=ellipse, label="{_fmt(node.utilities)}"];')
            return
        shape = "diamond" if node.is_chance else "box"
        out.append(f'  {ident(node.history)} [shape={shape}, label="{tree.agents[node.agent]}"];')
        for action, child in zip(node.actions, node.children):
            bold = ", style=bold, color=green" if plan.get(node.history) == action else ""
            out.append(f'  {ident(node.history)} -> {ident(child.history)} [label="{action}"{bold}];')
            walk(child)

    walk(tree.root)
    out.append("}")
    return "\n".join(out)


def tree_json(tree: GameTree, plan: Mapping[History, str]) -> dict[str, Any]:
    """A nested JSON document: every node with its agent (rho), actions (chi), children (sigma)."""

    def walk(node: Node) -> dict[str, Any]:
        if isinstance(node, Terminal):
            return {"history": list(node.history), "utilities": dict(zip(tree.agents, node.utilities))}
        assert isinstance(node, Decision)
        doc: dict[str, Any] = {
            "history": list(node.history),
            "agent": tree.agents[node.agent],
            "actions": list(node.actions),
            "chosen": plan.get(node.history),
            "children": [walk(c) for c in node.children],
        }
        if node.probabilities is not None:
            doc["probabilities"] = list(node.probabilities)
        return doc

    return {"agents": list(tree.agents), "root": walk(tree.root)}
