"""The "bring your own task" tutorial (docs/bring_your_own_task.md) stays true: its example
file gives the decisions and numbers the tutorial prints."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest

from hrcopt.scenario import load_scenario, parse_scenario

DOCS = Path(__file__).resolve().parents[1] / "docs"
EXAMPLE = DOCS / "examples" / "kitting.toml"


def decisions(metrics: str) -> list[tuple[str, tuple[float, ...]]]:
    doc = tomllib.loads(EXAMPLE.read_text())
    doc["scenario"]["metrics"] = metrics
    return [(s.profile["arm"], tuple(round(u, 4) for u in s.utilities)) for _, s in parse_scenario(doc, "kitting").decisions()]


@pytest.mark.parametrize("metrics, expected", [
    ("plain", [("pick", (3.5, 1.4)), ("pick", (0.0, 1.4)), ("recover", (-3.5, 2.1))]),
    ("fast", [("idle", (3.5, 0.0)), ("pick", (0.0, 1.4)), ("recover", (-3.5, 2.1))]),
    ("fast_but_gentle", [("pick", (1.4, 0.28)), ("pick", (0.0, 1.4)), ("recover", (-1.4, 2.1))]),
    ("adaptive", [("pick", (3.5, 1.4)), ("pick", (0.0, 1.4)), ("recover", (-3.5, 2.1))]),
])
def test_tutorial_steps(metrics, expected):
    assert decisions(metrics) == expected


def test_tutorial_careful_operator_and_quantities():
    scenario = load_scenario(EXAMPLE)
    assert scenario.quantities("adaptive") == {"t_fast": 36.3333, "t_plain": 33.4545}
    careful = scenario.with_behaviour("operator", {"pick": 0.85, "idle": 0.1, "drop": 0.05})
    assert careful.quantities("adaptive") == {"t_fast": 15.5789, "t_plain": 22.3889}
    assert [s.profile["arm"] for _, s in careful.decisions()] == ["idle", "pick", "recover"]


def test_tutorial_swapped_weights_wait_again():
    doc = tomllib.loads(EXAMPLE.read_text())
    doc["scenario"]["metrics"] = "fast_but_gentle"
    swapped = copy.deepcopy(doc)
    terms = swapped["metric_sets"]["fast_but_gentle"]["terms"]
    terms[0]["weight"], terms[1]["weight"] = 0.6, 0.4
    assert parse_scenario(swapped, "k").decide({"operator": "pick"}).profile["arm"] == "idle"


def test_tutorial_mentions_what_it_shows():
    text = (DOCS / "bring_your_own_task.md").read_text()
    for needle in ("hrcopt run kitting.toml", "hrcopt export-efg kitting.toml", "t_plain = 33.4545", "pick -> idle",
                   "'time_to_completion': 74.0", "{'time': 105.0, 'iterations': 3}"):
        assert needle in text
