"""``hrcopt run``, ``scenarios``, ``metrics`` and ``export-efg`` through the real console entry point."""

from __future__ import annotations

import json

from tests.conftest import run_cli


def test_run_json_c3():
    result = run_cli("run", "assembly_c3", "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert [d["profile"]["robot"] for d in doc["decisions"]] == ["w", "g", "c"]
    assert doc["quantities"] == {"t_C2": 42.2222, "t_C1": 49.3333}
    assert doc["simulation"]["games"] == 10000 and doc["simulation"]["time_improvement"] > 0


def test_run_text_and_mixed():
    result = run_cli("run", "simultaneous_handover")
    assert result.returncode == 0, result.stderr
    assert "human take 0.5, hold 0.5; robot take 0.5, hold 0.5" in result.stdout


def test_run_user_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("""
[scenario]
name = "two-button"
iteration_time = 10
method = "pief"
strategy = "spe"
metrics = "none"
[metric_sets.none]
terms = []
[[agents]]
name = "operator"
kind = "human"
actions = [{ name = "press", duration = 5, progress = 1 }, { name = "idle", duration = 0, progress = 0 }]
[[agents]]
name = "arm"
kind = "robot"
actions = [{ name = "help", duration = 10, progress = 1 }, { name = "idle", duration = 0, progress = 0 }]
""")
    doc = json.loads(run_cli("run", str(path), "--json").stdout)
    assert [d["profile"]["arm"] for d in doc["decisions"]] == ["help", "help"]


def test_bad_file_is_one_line_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[scenario]\nname = "x"\niteration_time = -1\n')
    result = run_cli("run", str(path))
    assert result.returncode == 2
    assert result.stdout == ""
    assert result.stderr.strip().count("\n") == 0
    assert result.stderr.startswith(f"hrcopt: error: {path}: agents: expected this key to be present")
    path.write_text('[scenario\n')
    result = run_cli("run", str(path))
    assert result.returncode == 2 and "expected valid TOML" in result.stderr


def test_export_efg_and_lists(tmp_path):
    out = tmp_path / "c2.efg"
    result = run_cli("export-efg", "assembly_c3", "--metrics", "C2", "-o", str(out))
    assert result.returncode == 0, result.stderr
    from hrcopt.interop.gambit import read_efg

    tree = read_efg(out.read_text())
    assert tree.agents == ("human", "robot") and len(tree.Z) == 9
    assert run_cli("export-efg", "simultaneous_handover").returncode == 2
    listed = json.loads(run_cli("scenarios", "--json").stdout)
    assert {"assembly_c1", "assembly_c2", "assembly_c3", "assembly_team", "simultaneous_handover",
            "weights_example"} <= {r["name"] for r in listed}
    catalogue = json.loads(run_cli("metrics", "--json").stdout)
    assert any(m["name"] == "posture" and m["measurable"] for m in catalogue["metrics"])
