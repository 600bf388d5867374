"""The paper's simulations end to end (Sec. 5.4, Supplementary Material 3-4): run the grid,
write every table and figure, a headline summary beside the paper's values, Table S2 beside
ours, ``summary.json`` and an ``index.md`` that links everything.

Values are never typed in here: ours come from the engine and the exact evaluator; the
paper's come from the captions/text (headline maxima, cited) and from
``hrcopt/data/table_s2.csv`` (Table S2, cited in the file).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path

import pandas as pd

from hrcopt.files import atomic_write, whole_folder
from hrcopt.tasks.assembly.tables import text_grid, write_tables
from hrcopt.sim.result import PointResult
from hrcopt.progress import ProgressBar
from hrcopt.tasks.assembly.sweep import Configuration, SweepResult, paper_configurations, run_sweep

__all__ = ["PAPER_HEADLINES", "TABLE_S2_COLUMNS", "load_table_s2", "headline_rows", "table_s2_comparison", "reproduce"]

#: The paper's headline maxima: (cubes, ratio) -> {quantity: (value %, where it is stated)}.
PAPER_HEADLINES = {
    (4, 5.0): {"time_improvement": (66.7, "Sec. 5.4.4.1 and Figure 7")},
    (3, 3.0): {"time_improvement": (40.0, "Supplementary Sec. 3, Figure S2"),
               "human_error_reduction": (27.9, "Supplementary Sec. 3, Figure S3")},
    (2, 1.0): {"human_error_reduction": (50.6, "Sec. 5.4.4.2 and Figure 8")},
}

#: Table S2's columns (relabelled, see the data file): column -> (cubes, ratio, quantity).
TABLE_S2_COLUMNS = {
    "fig7_time_improvement": (4, 5.0, "time_improvement"),
    "figS2_time_improvement": (3, 3.0, "time_improvement"),
    "fig8_error_reduction": (2, 1.0, "human_error_reduction"),
    "figS3_error_reduction": (3, 3.0, "human_error_reduction"),
}


def load_table_s2() -> pd.DataFrame:
    """Table S2's parsable cells (NaN where the cell was skipped), see ``data/table_s2.csv``."""
    with resources.files("hrcopt.data").joinpath("table_s2.csv").open("r", encoding="utf-8") as f:
        return pd.read_csv(f, comment="#")


def _key(p: PointResult) -> tuple[float, float]:
    return (round(p.i1, 6), round(p.i2, 6))


def _best(points: Sequence[PointResult], quantity: str) -> PointResult:
    return max(points, key=lambda p: getattr(p, quantity))


def headline_rows(sweep: SweepResult, exact: SweepResult | None = None) -> list[dict]:
    """Per configuration: the maximum time improvement and human-error reduction (Monte Carlo),
    where it is reached, the exact value at the same point and the exact maximum, and the
    paper's value where the paper gives one."""
    rows = []
    for config in sweep.configurations:
        points = sweep[config]
        exact_points = {_key(p): p for p in exact[config]} if exact is not None and config in exact.results else {}
        row: dict = {"configuration": config.label, "cubes": config.cubes, "ratio": config.ratio}
        for quantity, short in (("time_improvement", "time_improvement"), ("human_error_reduction", "human_error_reduction")):
            best = _best(points, quantity)
            row[f"max_{short}"] = getattr(best, quantity)
            row[f"max_{short}_at"] = [best.i1, best.i2]
            if exact_points:
                row[f"exact_{short}_there"] = getattr(exact_points[_key(best)], quantity)
                exact_best = _best(list(exact_points.values()), quantity)
                row[f"exact_max_{short}"] = getattr(exact_best, quantity)
                row[f"exact_max_{short}_at"] = [exact_best.i1, exact_best.i2]
            paper = PAPER_HEADLINES.get((config.cubes, config.ratio), {}).get(quantity) if config.ratio is not None else None
            row[f"paper_max_{short}"] = None if paper is None else paper[0]
            row[f"paper_max_{short}_source"] = None if paper is None else paper[1]
        rows.append(row)
    return rows


def table_s2_comparison(sweep: SweepResult, exact: SweepResult | None = None) -> pd.DataFrame:
    """Table S2's cells beside ours (Monte Carlo, and exact if given), one row per (model, column)."""
    table = load_table_s2()
    out = []
    for column, (cubes, ratio, quantity) in TABLE_S2_COLUMNS.items():
        try:
            ours = {_key(p): p for p in sweep.find(cubes, ratio)}
        except KeyError:
            continue
        exact_points = {}
        if exact is not None:
            try:
                exact_points = {_key(p): p for p in exact.find(cubes, ratio)}
            except KeyError:
                exact_points = {}
        for _, r in table.iterrows():
            published = r[column]
            if isinstance(published, float) and math.isnan(published):
                continue
            key = (round(float(r["I1"]), 6), round(float(r["I2"]), 6))
            if key not in ours:
                continue
            out.append({
                "column": column, "cubes": cubes, "ratio": ratio, "quantity": quantity, "I1": key[0], "I2": key[1],
                "published": float(published), "ours": getattr(ours[key], quantity),
                "exact": getattr(exact_points[key], quantity) if key in exact_points else None,
            })
    return pd.DataFrame(out, columns=["column", "cubes", "ratio", "quantity", "I1", "I2", "published", "ours", "exact"])


def _rel(path: Path, root: Path) -> str:
    return path.relative_to(root).as_posix()


def _fmt(x: object, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, (list, tuple)):
        return "(" + ", ".join(f"{v:g}" for v in x) + ")"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def _index_markdown(root: Path, sweep: SweepResult, headlines: list[dict], s2: pd.DataFrame,
                    files: dict[str, dict], paper_files: dict[str, dict], s2_files: dict[str, Path]) -> str:
    mode = "exact evaluation" if sweep.exact else f"Monte Carlo, {sweep.games} paired games per point, seed {sweep.seed}"
    lines = [
        "# Simulations of Sec. 5.4 (Hani Daniel Zakaria et al., 2021), reproduced with hrcopt",
        "",
        f"Results: {mode}. Human models: the paper's 65 (I1, I2) points unless a grid was given.",
        "C3 is the framework's robot with Eq. 14's rewards; C1 the state of the art; paired games (each C1 game replays",
        "the C3 game's human actions). Time improvement: Eq. 16; human-error reduction: Eq. 17.",
        "",
        "## Headline figures",
        "",
        "| configuration | max time improvement % (at I1, I2) | exact there | exact max | paper | max human-error reduction % (at I1, I2) | exact there | exact max | paper |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in headlines:
        lines.append(
            f"| {r['configuration']} | {_fmt(r['max_time_improvement'])} {_fmt(r['max_time_improvement_at'])} | "
            f"{_fmt(r.get('exact_time_improvement_there'))} | {_fmt(r.get('exact_max_time_improvement'))} | "
            f"{_fmt(r['paper_max_time_improvement'], 1)} | "
            f"{_fmt(r['max_human_error_reduction'])} {_fmt(r['max_human_error_reduction_at'])} | "
            f"{_fmt(r.get('exact_human_error_reduction_there'))} | {_fmt(r.get('exact_max_human_error_reduction'))} | "
            f"{_fmt(r['paper_max_human_error_reduction'], 1)} |"
        )
    lines += ["", "Paper values: " + "; ".join(
        f"{cubes} cubes 1:{ratio:g} {q.replace('_', ' ')} {v[0]} % ({v[1]})"
        for (cubes, ratio), d in PAPER_HEADLINES.items() for q, v in d.items()) + ".",
        "A maximum over 65 noisy Monte Carlo estimates is biased upwards; the exact columns have no sampling error.", ""]
    lines += ["## The paper's figures", ""]
    for name, fmts in paper_files.items():
        links = " · ".join(f"[{fmt.upper()}]({_rel(p, root)})" for fmt, p in fmts.items())
        lines.append(f"- {name}: {links}")
    lines += ["", "## Table S2 beside ours", ""]
    if len(s2):
        lines.append(f"{len(s2)} parsable cells of Table S2 (skipped cells are listed in `hrcopt/data/table_s2.csv`): "
                     + " · ".join(f"[{k.upper()}]({_rel(p, root)})" for k, p in s2_files.items()))
        diff = (s2["ours"] - s2["published"]).abs()
        lines.append(f"Largest |ours - published|: {diff.max():.2f} percentage points; median {diff.median():.2f}.")
    else:
        lines.append("(the grid does not contain Table S2's configurations)")
    drawn = any("figures" in f for f in files.values())
    lines += ["", "## Per configuration", ""]
    if not drawn:
        lines += ["The authors' six figures of each configuration (time difference, time improvement, human-error",
                  "reduction; 2-D and 3-D) were not drawn: `hrcopt reproduce --authors-figures` draws them.", ""]
    lines += ["| configuration | table | CSV | Parquet |" + (
              " authors' figures (fig1-fig6: time difference, time improvement, human-error reduction; 2-D, 3-D) |"
              if drawn else ""), "|---|---|---|---|" + ("---|" if drawn else "")]
    for label, f in files.items():
        t = f["tables"]
        row = f"| {label} | [txt]({_rel(t['txt'], root)}) | [csv]({_rel(t['csv'], root)}) | [parquet]({_rel(t['parquet'], root)}) |"
        if drawn:
            figs = " ".join(k + " " + " ".join(f"[{fmt}]({_rel(path, root)})" for fmt, path in v.items())
                            for k, v in f.get("figures", {}).items())
            row += f" {figs or '-'} |"
        lines.append(row)
    lines += ["", "Machine-readable summary: [summary.json](summary.json).", ""]
    return "\n".join(lines)


def _clean(value):
    if isinstance(value, float) and (math.isnan(value) or math.isinf(value)):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    return value


def _figure_jobs(n: int) -> int:
    """Processes drawing ``n`` figure jobs: one per CPU (at most 4), one if there is only one."""
    import os

    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return 1 if n < 2 else max(1, min(cpus, n, 4))


def reproduce(out: Path | str = "results", games: int = 10_000, seed: int = 1, workers: int | None = None,
              cluster: str | None = None, configurations: Sequence[Configuration] | None = None,
              figures: bool = True, authors_figures: bool = False, formats: Sequence[str] = ("png", "svg"),
              progress: bool | None = None, log: Callable[[str], None] | None = None) -> dict:
    """Run the paper's sweep (Monte Carlo and exact), write tables, the paper's figures (7, 8, S2,
    S3; ``figures``), Table S2 beside ours, ``summary.json`` and ``index.md`` into ``out``; return
    the summary. ``authors_figures``: also the six figures of every configuration that the
    authors' script drew (144 more on the paper's grid; matplotlib needs about 0.1 s of CPU a
    file, so they multiply the run's time by about 4 on 2 cores). Each table is written when its
    configuration finishes, into a new folder beside ``out`` that replaces it once the run is
    complete (:func:`hrcopt.files.whole_folder`: an interrupted re-run leaves the old run as it was)."""
    say = log or (lambda _m: None)
    with whole_folder(out) as folder:
        summary = _reproduce(folder.path, games, seed, workers, cluster, configurations, figures, authors_figures, formats,
                             progress, say)
    say(f"wrote {folder.target / 'index.md'}")
    return summary


def _reproduce(root: Path, games: int, seed: int, workers: int | None, cluster: str | None,
               configurations: Sequence[Configuration] | None, figures: bool, authors_figures: bool, formats: Sequence[str],
               progress: bool | None, say: Callable[[str], None]) -> dict:
    """:func:`reproduce` into the folder ``root``."""
    configs = tuple(paper_configurations() if configurations is None else configurations)
    files: dict[str, dict] = {c.label: {} for c in configs}

    def tables_for(config: Configuration, rows: tuple[PointResult, ...]) -> None:
        files[config.label]["tables"] = write_tables(rows, root / "tables", config.slug)

    say(f"simulating {len(configs)} configurations x {games} paired games per point")
    sweep = run_sweep(configs, games=games, seed=seed, workers=workers, cluster=cluster, progress=progress,
                      on_result=tables_for)
    say("exact evaluation of the same grid")
    exact = run_sweep(configs, exact=True, progress=False)
    for config in configs:
        write_tables(exact[config], root / "tables" / "exact", config.slug)
    paper_files: dict[str, dict] = {}
    if figures or authors_figures:
        from hrcopt.tasks.assembly.figures import PAPER_FIGURES, authors_figures as six_figures, paper_figure

        say("drawing figures")
        # one job a configuration (its six figures), one a paper figure; the bar counts jobs
        drawn = configs if authors_figures else ()
        jobs: list[tuple[str, Callable, tuple]] = [
            (config.label, six_figures, (sweep[config], config.label, root / "figures", config.slug, formats, exact[config]))
            for config in drawn]
        for fig in PAPER_FIGURES if figures else ():
            try:
                points = sweep.find(fig.cubes, fig.ratio)
            except KeyError:
                continue
            jobs.append((fig.name, paper_figure, (points, fig, root / "paper", formats, exact.find(fig.cubes, fig.ratio))))

        def store(k: int, result: dict) -> None:
            name = jobs[k][0]
            if k < len(drawn):
                files[name]["figures"] = result
            else:
                paper_files[name] = result

        processes = _figure_jobs(len(jobs))
        with ProgressBar(len(jobs), progress, title="drawing figures") as bar:
            if processes > 1:
                from concurrent.futures import ProcessPoolExecutor, as_completed

                with ProcessPoolExecutor(max_workers=processes) as pool:
                    futures = {pool.submit(draw, *args): k for k, (_, draw, args) in enumerate(jobs)}
                    for future in as_completed(futures):
                        k = futures[future]
                        store(k, future.result())
                        bar.advance(jobs[k][0])
            else:
                for k, (name, draw, args) in enumerate(jobs):
                    store(k, draw(*args))
                    bar.advance(name)
        paper_files = {fig.name: paper_files[fig.name] for fig in PAPER_FIGURES if fig.name in paper_files}
    headlines = headline_rows(sweep, exact)
    s2 = table_s2_comparison(sweep, exact)
    s2_files = {
        "csv": atomic_write(root / "paper" / "table_s2_comparison.csv", lambda p: s2.to_csv(p, index=False)),
        "txt": atomic_write(root / "paper" / "table_s2_comparison.txt",
                            lambda p: p.write_text(text_grid(s2), encoding="utf-8")),
    }
    summary = _clean({
        "games": games, "seed": seed, "configurations": len(configs), "points_per_configuration": len(sweep[configs[0]]),
        "headlines": headlines,
        "table_s2": {"cells": int(len(s2)),
                     "max_abs_difference": float((s2["ours"] - s2["published"]).abs().max()) if len(s2) else None},
    })
    atomic_write(root / "summary.json", lambda p: p.write_text(json.dumps(summary, indent=2), encoding="utf-8"))
    index = _index_markdown(root, sweep, headlines, s2, files, paper_files, s2_files)
    atomic_write(root / "index.md", lambda p: p.write_text(index, encoding="utf-8"))
    return summary
