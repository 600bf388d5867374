"""The documents the commands print from a scenario: the decisions of ``hrcopt run`` and its
simulation, and the comparison of robots against the optimum (Eq. 8), which no robot beats."""

from __future__ import annotations

import pytest

from hrcopt.scenario import compare_document, load_scenario, run_document, simulation_document


def test_run_document():
    doc = run_document(load_scenario("assembly_c3"))
    assert doc["scenario"] == "assembly-c3"
    assert [d["profile"]["robot"] for d in doc["decisions"]] == ["w", "g", "c"]
    assert set(doc["quantities"]) == {"t_C1", "t_C2"}
    sim = doc["simulation"]
    assert sim["metrics"] == ["C3", "C1"] and sim["games"] == 10000 and sim["units"] == 4


def test_the_exact_simulation_document_matches_the_exact_evaluation():
    s = load_scenario("assembly_c3")
    doc = simulation_document(s, ["C3", "C1"], exact=True)
    evaluation = s.evaluate(["C3", "C1"])
    assert doc["games"] is None and doc["exact"]
    for name in ("C3", "C1"):
        assert doc["results"][name]["mean"] == pytest.approx(evaluation[name].mean, abs=1e-12)
    c3, c1 = doc["results"]["C3"]["mean"], doc["results"]["C1"]["mean"]
    [row] = doc["comparisons"]
    assert (row["robot"], row["baseline"]) == ("C3", "C1")
    assert row["time_improvement"] == pytest.approx((c1 - c3) / c1 * 100.0)
    assert "standard_error" not in row and "standard_error" not in doc["results"]["C3"]  # exact: nothing sampled


def test_no_robot_of_the_comparison_beats_the_optimum():
    doc = compare_document(load_scenario("assembly_c3"))
    assert doc["robots"] == ["C3", "C1", "C2", "optimal"]  # the file's metric sets in its order, then the optimum
    assert doc["gap_to_optimal_pct"]["optimal"] == 0.0
    assert all(gap >= -1e-9 for gap in doc["gap_to_optimal_pct"].values())
