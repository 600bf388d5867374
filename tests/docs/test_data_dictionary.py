"""docs/data.md defines every column of every table hrcopt writes, in one place: each file the
commands write has exactly the columns its section lists (no column undefined, none stale)."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from hrcopt.cli.main import run_app
from hrcopt.tasks.assembly.paper import reproduce
from hrcopt.tasks.assembly.sweep import paper_configurations
from hrcopt.study import Study, StudySettings, StudyStore, load_puzzles

ROOT = Path(__file__).resolve().parents[2]
DICTIONARY = ROOT / "docs" / "data.md"


def documented() -> dict[tuple[str, str], list[str]]:
    """(command, file) -> the columns its table in data.md lists, in order."""
    out: dict[tuple[str, str], list[str]] = {}
    command = file = None
    for line in DICTIONARY.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            command = re.search(r"`([^`]+)`", line).group(1)
        elif line.startswith("### "):
            file = re.search(r"`([^`]+)`", line).group(1)
            out[(command, file)] = []
        elif line.startswith("| `") and file is not None:
            out[(command, file)].append(re.match(r"\| `([^`]+)`", line).group(1))
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[tuple[str, str], Path]:
    folder = tmp_path_factory.mktemp("data")
    reproduce(folder / "results", games=100, configurations=paper_configurations(cubes=(2, 3), ratios=(1.0, 3.0)),
              figures=False, progress=False)
    assert run_app(["compare", "--out", str(folder / "compare"), "--cubes", "2", "--ratios", "3", "--games", "20",
                    "--no-figures"]) == 0
    study = Study(StudyStore(folder / "study.sqlite"), load_puzzles())
    sid = study.create_participant(StudySettings(robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    study.start(sid)
    for k, (cube, slot) in enumerate([("blue", "A"), ("orange", "A"), ("blue", "B")], start=1):
        study.play_turn(sid, cube, slot, expected_turn=k)
    db = str(folder / "study.sqlite")
    assert run_app(["study", "export", "--db", db, "--out", str(folder / "export"), "--format", "csv", "--with-access-keys"]) == 0
    assert run_app(["study", "report", "--db", db, "--out", str(folder / "report")]) == 0
    assert run_app(["study", "fit", "--db", db, "--out", str(folder / "fit"), "--bootstrap", "5", "--no-figures"]) == 0
    model = str(folder / "fit" / "model.json")
    assert run_app(["study", "predict", "--model", model, "--draws", "3", "--per-draw", "2", "--out", str(folder / "predict")]) == 0
    assert run_app(["bayes", "--prior", "2,1,1", "--cubes", "2", "--horizon", "5", "--humans", "3", "--out", str(folder / "bayes")]) == 0
    assert run_app(["bayes", "--grid", "--cubes", "2", "--horizon", "4", "--out", str(folder / "bayes")]) == 0
    assert run_app(["study-grid", str(ROOT / "docs" / "examples" / "handover.toml"), "--step", "0.5", "--games", "20",
                    "--no-figures", "--out", str(folder / "grid")]) == 0
    return {
        ("hrcopt study-grid", "grid.csv"): folder / "grid" / "grid.csv",
        **{("hrcopt study fit", f"{name}.csv"): folder / "fit" / f"{name}.csv"
           for name in ("population", "participants", "durations", "learning", "checks")},
        ("hrcopt study predict", "predict.csv"): folder / "predict" / "predict.csv",
        ("hrcopt bayes", "bayes.csv"): folder / "bayes" / "bayes.csv",
        ("hrcopt bayes", "bayes_grid.csv"): folder / "bayes" / "bayes_grid.csv",
        ("hrcopt reproduce", "tables/cubesK_ratioR.csv"): folder / "results" / "tables" / "cubes2_ratio1.csv",
        ("hrcopt reproduce", "tables/exact"): folder / "results" / "tables" / "exact" / "cubes3_ratio3.csv",
        ("hrcopt reproduce", "paper/table_s2_comparison.csv"): folder / "results" / "paper" / "table_s2_comparison.csv",
        ("hrcopt reproduce", "src/hrcopt/data/table_s2.csv"): ROOT / "src" / "hrcopt" / "data" / "table_s2.csv",
        ("hrcopt compare", "comparison.csv"): folder / "compare" / "comparison.csv",
        ("hrcopt compare", "gaps_by_configuration.csv"): folder / "compare" / "gaps_by_configuration.csv",
        ("hrcopt compare", "adaptive.csv"): folder / "compare" / "adaptive.csv",
        ("hrcopt study export", "participants.csv"): folder / "export" / "participants.csv",
        ("hrcopt study export", "sessions.csv"): folder / "export" / "sessions.csv",
        ("hrcopt study export", "puzzles.csv"): folder / "export" / "puzzles.csv",
        ("hrcopt study export", "turns.csv"): folder / "export" / "turns.csv",
        ("hrcopt study report", "table3.csv"): folder / "report" / "table3.csv",
        ("hrcopt study report", "sessions.csv"): folder / "report" / "sessions.csv",
        ("hrcopt study report", "figure5.csv"): folder / "report" / "figure5.csv",
    }


def test_every_table_written_has_exactly_the_documented_columns(written):
    doc = documented()
    for (command, file), path in written.items():
        key = (command, "tables/cubesK_ratioR.csv") if file == "tables/exact" else (command, file)
        assert key in doc, f"docs/data.md has no section for {command}: {file}"
        columns = list(pd.read_csv(path, comment="#", nrows=0).columns)
        assert columns == doc[key], f"{path.name}: written {columns}, documented {doc[key]}"
    # and no section documents a file that nothing writes
    assert set(doc) == {k if k[1] != "tables/exact" else (k[0], "tables/cubesK_ratioR.csv") for k in written}


def test_every_column_has_a_unit_and_a_meaning():
    for line in DICTIONARY.read_text(encoding="utf-8").splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert len(cells) == 3 and all(cells), line
