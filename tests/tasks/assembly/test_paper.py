"""The paper's numbers (:mod:`hrcopt.tasks.assembly.paper`): Table S2's data file, the headlines and the
comparison with Table S2, and ``reproduce``'s index.md, summary.json and figures (on a reduced
grid)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from hrcopt.tasks.assembly.paper import headline_rows, load_table_s2, reproduce, table_s2_comparison
from hrcopt.tasks.assembly.sweep import paper_configurations, run_sweep


def test_table_s2_data_file():
    t = load_table_s2()
    assert list(t.columns) == ["I1", "I2", "I3", "fig7_time_improvement", "figS2_time_improvement",
                               "fig8_error_reduction", "figS3_error_reduction"]
    assert ((t["I1"] + t["I2"] + t["I3"]).round(6) == 1).all()
    assert t.iloc[-1]["fig7_time_improvement"] == pytest.approx(66.6666666667)
    # Eq. 17 gives 0 where I3 = 0
    zero = t[t["I3"].round(2) == 0]
    assert (zero["fig8_error_reduction"].fillna(0) == 0).all()


def test_headlines_and_comparison(small):
    exact = run_sweep(small.configurations, exact=True, progress=False)
    [row] = headline_rows(small, exact)
    assert row["max_time_improvement"] == pytest.approx(200 / 3) and row["max_time_improvement_at"] == [1.0, 0.0]
    assert row["exact_max_time_improvement"] == pytest.approx(200 / 3)
    assert row["paper_max_time_improvement"] == 66.7
    s2 = table_s2_comparison(small, exact)
    assert set(s2["column"]) == {"fig7_time_improvement"} and len(s2) >= 45


def test_reproduce_writes_a_linked_index(tmp_path):
    configs = paper_configurations(ratios=(1.0, 3.0), cubes=(2, 3))
    summary = reproduce(tmp_path, games=200, seed=3, configurations=configs, formats=("png",), authors_figures=True)
    index = (tmp_path / "index.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", index)
    assert len(links) >= 4 * (3 + 6) + 3
    assert len(list((tmp_path / "figures").glob("*.png"))) == 4 * 6
    for link in links:
        assert (tmp_path / link).exists(), link
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    assert len(on_disk["headlines"]) == 4
    assert {h["configuration"] for h in on_disk["headlines"]} == {c.label for c in configs}
    assert (tmp_path / "paper" / "figure_8.png").exists() and (tmp_path / "paper" / "figure_s3.png").exists()


def test_reproduce_draws_the_papers_figures_and_the_authors_on_request(tmp_path):
    """By default the paper's Figures 7, 8, S2, S3 only (in every format asked for); the index
    says how to draw the authors' six figures of each configuration and links every file."""
    configs = paper_configurations(ratios=(1.0, 3.0), cubes=(2, 3))
    reproduce(tmp_path, games=100, seed=3, configurations=configs, formats=("png", "svg"), progress=False)
    assert not (tmp_path / "figures").exists()
    assert sorted(p.name for p in (tmp_path / "paper").glob("figure_*")) == [
        "figure_8.png", "figure_8.svg", "figure_s2.png", "figure_s2.svg", "figure_s3.png", "figure_s3.svg"]
    index = (tmp_path / "index.md").read_text()
    assert "hrcopt reproduce --authors-figures" in index
    for link in re.findall(r"\]\(([^)]+)\)", index):
        assert (tmp_path / link).exists(), link
    reproduce(tmp_path / "svg", games=100, seed=3, configurations=configs[:1], formats=("svg",), authors_figures=True,
              figures=False, progress=False)
    index = (tmp_path / "svg" / "index.md").read_text()
    assert "[svg](figures/cubes2_ratio1_fig6.svg)" in index and not (tmp_path / "svg" / "paper" / "figure_8.svg").exists()
    assert not list(tmp_path.rglob("*.tmp"))


def test_an_interrupted_rerun_of_reproduce_leaves_the_earlier_run_whole(tmp_path):
    """Ctrl-C (KeyboardInterrupt) during a re-run into the same folder, after the new run's tables
    were written: the folder is the earlier run's, its index, summary and tables together."""
    configs = paper_configurations(ratios=(1.0,), cubes=(2,))
    out = tmp_path / "R"
    reproduce(out, games=100, seed=3, configurations=configs, figures=False, progress=False)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def interrupt(message: str) -> None:
        if message.startswith("exact evaluation"):  # the Monte Carlo tables of seed 4 are written by now
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reproduce(out, games=100, seed=4, configurations=configs, figures=False, progress=False, log=interrupt)
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["R"]
    reproduce(out, games=100, seed=4, configurations=configs, figures=False, progress=False)
    assert json.loads((out / "summary.json").read_text())["seed"] == 4
    assert (out / "tables" / "cubes2_ratio1.csv").read_bytes() != before[Path("tables/cubes2_ratio1.csv")]
