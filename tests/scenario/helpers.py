"""Shared helpers of the scenario tests: the shipped documents and the paper's grid settings."""

from __future__ import annotations

from hrcopt.scenario import parse_scenario, read_document


def shipped_doc(name: str) -> dict:
    """A shipped scenario file as a parsed TOML document, over the file it extends (a fresh copy)."""
    return read_document(name)


def assembly_doc(case: str) -> dict:
    return shipped_doc(f"assembly_{case.lower()}")


def paper_durations(ratio: float, human: float = 15.0) -> dict:
    """The simulations' durations of Sec. 5.4.3 as per-action durations of the files' agents:
    t_h = {h, 0, h}, t_r = {h k, 0, h k}."""
    return {"human": {"g": human, "b": human}, "robot": {"g": human * ratio, "c": human * ratio}}


def at_ratio(scenario, ratio: float, cubes: int | None = None):
    """A shipped assembly scenario with the simulations' durations (t = t_h + t_r, the nominal
    iteration of Eq. 12) and, if given, the puzzle's size."""
    return scenario.with_parameters(units=cubes, durations=paper_durations(ratio), iteration_time=15.0 + 15.0 * ratio)


def parse(doc: dict, source: str = "test.toml"):
    return parse_scenario(doc, source)
