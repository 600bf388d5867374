"""Tables and figures of ``hrcopt compare``: C1, C3, the optimum and the adaptive robot over the
paper's grid, with the gap of C3 to the optimum per configuration. Nothing here recomputes a
result: the numbers come from :func:`hrcopt.sim.optimal.compare_grid` (exact) and
:func:`hrcopt.sim.adaptive.adaptive_grid` (Monte Carlo).

Files written in the output folder:

* ``comparison.csv``: one row per (pass time, cubes, ratio, I1, I2): exact mean and std of the
  time for C1, C2, C3 and the optimum, the gap of C3 to the optimum (% and s), expected human
  errors per task and their reduction against C1, Eq. 17 for C1, C3 and the optimum.
* ``gaps_by_configuration.csv``: per (pass time, cubes, ratio), the largest and the mean gap.
* ``adaptive.csv``: the adaptive robot's mean time, its known-model counterpart, the regret, each
  Monte Carlo figure with its standard error and 95 % interval (``_se``, ``_ci_low``, ``_ci_high``).
* ``headline.json``: the largest and mean gap per pass time, the adaptive robot's regret (with
  ``standard_error`` and ``interval_95``).
* Figures (PNG): ``gaps_pass{t}s`` (largest and mean gap per configuration), ``times_{n}cubes_1to{k}_pass{t}s``
  (the four robots' times per human, the configurations of Figures 7 and S2) and
  ``errors_{n}cubes_1to{k}`` (Eq. 17 against the expected-errors reduction, Figure 8's configuration).
  Every figure marks its maximum; series that coincide are drawn once with both names.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg", force=False)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from hrcopt.files import atomic_write, whole_folder  # noqa: E402
from hrcopt.sim.adaptive import AdaptiveResult  # noqa: E402
from hrcopt.sim.result import mean_estimate, uncertainty  # noqa: E402
from hrcopt.tasks.assembly import MODEL_SET, REFERENCE_SET  # noqa: E402
from hrcopt.tasks.assembly.compare import Comparison, headline  # noqa: E402

__all__ = ["comparison_frame", "adaptive_frame", "gaps_by_configuration", "headline_document", "write_compare"]

#: (cubes, ratio) of the paper's figures: Figure 7 (4 cubes, 1:5), S2 (3 cubes, 1:3), Figure 8 (2 cubes, 1:1).
TIME_FIGURES = ((4, 5.0), (3, 3.0))
ERROR_FIGURES = ((2, 1.0),)


def comparison_frame(comparisons: Sequence[Comparison]) -> pd.DataFrame:
    return pd.DataFrame([c.row() for c in comparisons])


def adaptive_frame(results: Sequence[AdaptiveResult]) -> pd.DataFrame:
    return pd.DataFrame([r.row() for r in results])


def gaps_by_configuration(frame: pd.DataFrame) -> pd.DataFrame:
    keys = ["correction", "human_pass_time", "cubes", "ratio"]
    g = frame.groupby(keys)["gap_C3_optimal_pct"]
    out = pd.DataFrame({"largest_gap_pct": g.max(), "mean_gap_pct": g.mean(),
                        "points_improved": frame.assign(improved=frame["gap_C3_optimal_pct"] > 1e-9).groupby(keys)["improved"].sum()})
    return out.reset_index()


def headline_document(comparisons: Sequence[Comparison], adaptive: Sequence[AdaptiveResult] = (),
                      command: str | None = None) -> dict:
    """The headline: per pass time the largest and the mean gap of C3 to the optimum, where the
    largest is, and the adaptive robot's regret (mean over the points, largest relative), each
    Monte Carlo figure with its standard error and 95 % interval (the points are seeded apart:
    the mean's by :func:`~hrcopt.sim.result.mean_estimate`; the largest's is that point's)."""
    doc: dict = {"command": command, "gaps": []}
    for h in headline(comparisons):
        w = h.worst
        doc["gaps"].append({
            "human_pass_time": h.human_pass_time, "correction": h.correction, "points": h.points,
            "largest_gap_pct": h.largest_gap, "mean_gap_pct": h.mean_gap, "points_improved": h.improved_points,
            "largest_at": {"cubes": w.cubes, "ratio": w.ratio, "I1": w.i1, "I2": w.i2,
                           f"time_{MODEL_SET}": w.time[MODEL_SET], "time_optimal": w.time["optimal"]},
        })
    if adaptive:
        groups: dict[tuple[float, str], list[AdaptiveResult]] = {}
        for r in adaptive:
            groups.setdefault((float(r.labels["human_pass_time"]), r.planner), []).append(r)
        doc["adaptive"] = []
        for (t, planner), rows in sorted(groups.items()):
            points = [r.figures() for r in rows]
            relative = [f["relative_regret_pct"] for f in points]
            figures = {"mean_regret_s": mean_estimate([f["regret"] for f in points]),
                       "mean_relative_regret_pct": mean_estimate(relative),
                       "largest_relative_regret_pct": max(relative, key=lambda e: e.mean)}
            doc["adaptive"].append({"human_pass_time": t, "planner": planner, "points": len(rows), "games": rows[0].games,
                                    **{k: e.mean for k, e in figures.items()}, **uncertainty(figures)})
    return doc


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    return atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))


#: the gid of the artist that marks a figure's maximum (as in :mod:`hrcopt.tasks.assembly.figures`)
MAXIMUM = "maximum"


def _mark_maximum(ax, x: float, y: float, text: str) -> None:  # noqa: ANN001 - a matplotlib Axes
    """A star at the maximum and its label in a box placed where it covers no plotted point."""
    from hrcopt.tasks.assembly.figures import MAXIMUM_BOX, place_clear_of_points

    ax.plot([x], [y], "*", color="#d62728", markeredgecolor="k", markersize=15, zorder=6, gid=MAXIMUM)
    box = ax.annotate(text, xy=(x, y), xytext=(0.5, 0.5), textcoords="axes fraction", ha="left", va="top", fontsize=8,
                      bbox=dict(boxstyle="round", fc="white", ec="0.6"), arrowprops=dict(arrowstyle="->", shrinkB=8), zorder=7,
                      gid=MAXIMUM_BOX)
    place_clear_of_points(ax.figure, ax, box)


def i1_groups(rows: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The x of each row (the grid's humans in order, I1 then I2) with a gap of one between I1
    groups, and where each group starts (a line is drawn per group, never across two)."""
    i1 = rows["I1"].round(6).to_numpy()
    starts = np.flatnonzero(np.r_[True, i1[1:] != i1[:-1]]) if len(rows) else np.array([], dtype=int)
    group = np.cumsum(np.isin(np.arange(len(rows)), starts)) - 1
    return np.arange(len(rows)) + group, starts


def _by_group(x: np.ndarray, starts: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``values`` with a NaN before each group after the first: matplotlib breaks the line there."""
    cut = starts[1:]
    return np.insert(np.asarray(x, dtype=float), cut, np.nan), np.insert(np.asarray(values, dtype=float), cut, np.nan)


def _i1_ticks(ax, rows: pd.DataFrame, x: np.ndarray, starts: np.ndarray) -> None:  # noqa: ANN001 - a matplotlib Axes
    """One tick per I1 group, at its middle, labelled with its I1 (I2 runs from 0 within each group)."""
    ends = np.r_[starts[1:], len(rows)] - 1
    ax.set_xticks([(x[a] + x[b]) / 2 for a, b in zip(starts, ends)], [f"{rows['I1'].iloc[a]:g}" for a in starts], fontsize=8)
    ax.set_xlabel("human's I1 (within each group, I2 = 0, 0.1, ..., 1 - I1)")


def plot_series(ax, x: np.ndarray, series: Sequence[tuple[str, np.ndarray, str]],  # noqa: ANN001
                starts: np.ndarray | None = None) -> list[str]:
    """Plot (label, values, style) series; series equal to an earlier one are drawn once, with
    the labels joined ("A = B"), so that no line hides under another with its own legend
    entry; given the ``starts`` of the I1 groups (:func:`i1_groups`), one line per group.
    Returns the legend labels drawn."""
    groups: list[tuple[list[str], np.ndarray, str]] = []
    for label, values, style in series:
        values = np.asarray(values, dtype=float)
        for group in groups:
            if group[1].shape == values.shape and np.allclose(group[1], values, equal_nan=True, atol=1e-9):
                group[0].append(label)
                break
        else:
            groups.append(([label], values, style))
    labels = []
    for names, values, style in groups:
        label = " = ".join(names)
        xs, ys = (x, values) if starts is None else _by_group(x, starts, values)
        ax.plot(xs, ys, style, ms=3, lw=1, label=label)
        labels.append(label)
    return labels


def gaps_figure(gaps: pd.DataFrame, pass_time: float, correction: str) -> Figure:
    rows = gaps[(gaps["human_pass_time"] == pass_time) & (gaps["correction"] == correction)]
    fig = Figure(figsize=(10, 4), layout="constrained")
    for k, (column, title) in enumerate((("largest_gap_pct", "Largest"), ("mean_gap_pct", "Mean"))):
        ax = fig.add_subplot(1, 2, k + 1)
        table = rows.pivot(index="cubes", columns="ratio", values=column)
        image = ax.imshow(table.values, cmap="viridis", aspect="auto", origin="lower")
        ax.set_xticks(range(table.shape[1]), [f"1:{r:g}" for r in table.columns])
        ax.set_yticks(range(table.shape[0]), [str(c) for c in table.index])
        for i in range(table.shape[0]):
            for j in range(table.shape[1]):
                value = table.values[i, j]
                ax.text(j, i, f"{value:.1f}", ha="center", va="center", fontsize=8,
                        color="k" if image.norm(value) > 0.6 else "w")
        i, j = np.unravel_index(np.nanargmax(table.values), table.shape)
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="#d62728", lw=3, gid=MAXIMUM))
        ax.set_xlabel("t_h / t_r")
        ax.set_ylabel("cubes")
        # the maximum is named in the title (a label by its cell covered a tick of the bottom row)
        ax.set_title(f"{title} gap C3 -> optimum (% of C3's time)\n{pass_time:g} s human passes, {correction} corrections; "
                     f"maximum {table.values[i, j]:.1f} % (red)", fontsize=9)
        fig.colorbar(image, ax=ax, label="gap (%)")
    return fig


def times_figure(frame: pd.DataFrame, adaptive: pd.DataFrame | None, cubes: int, ratio: float, pass_time: float,
                 correction: str) -> Figure:
    rows = frame[(frame["cubes"] == cubes) & (frame["ratio"] == ratio) & (frame["human_pass_time"] == pass_time)
                 & (frame["correction"] == correction)].reset_index(drop=True)
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_yscale("log")
    x, starts = i1_groups(rows)
    plot_series(ax, x, [(f"{case} (exact)", rows[f"time_{case}"].to_numpy(), style)
                        for case, style in ((REFERENCE_SET, "o-"), (MODEL_SET, "s-"), ("optimal", "^-"))], starts)
    if adaptive is not None and len(adaptive):
        a = adaptive[(adaptive["cubes"] == cubes) & (adaptive["ratio"] == ratio) & (adaptive["human_pass_time"] == pass_time)]
        where = {(round(i1, 6), round(i2, 6)): xk for i1, i2, xk in zip(rows["I1"], rows["I2"], x)}
        for planner, part in a.groupby("planner"):
            at = [where.get((round(i1, 6), round(i2, 6)), np.nan) for i1, i2 in zip(part["I1"], part["I2"])]
            ax.plot(at, part["adaptive_mean"], "x", ms=4, label=f"adaptive {planner} (Monte Carlo)")
    if len(rows):
        k = int(np.argmax(rows["gap_C3_optimal_s"].to_numpy()))
        _mark_maximum(ax, x[k], rows["time_C3"].iloc[k],
                      f"largest gap C3 -> optimum: {rows['gap_C3_optimal_s'].iloc[k]:.1f} s "
                      f"({rows['gap_C3_optimal_pct'].iloc[k]:.1f} %) at I1 = {rows['I1'].iloc[k]:g}, I2 = {rows['I2'].iloc[k]:g}")
    _i1_ticks(ax, rows, x, starts)
    ax.set_ylabel("expected time to completion (s)")
    ax.set_title(f"Expected time to completion of each robot: {cubes} cubes, t_h/t_r = 1/{ratio:g}, human pass {pass_time:g} s")
    ax.legend(fontsize=8)
    return fig


def errors_figure(frame: pd.DataFrame, cubes: int, ratio: float, pass_time: float, correction: str) -> Figure:
    """Eq. 17 for C1's own games and for C3's, against the reduction of the expected number of
    human errors per task (C3 and the optimum against C1). Eq. 17 of C1 is not 0 although C1
    does not change the human: the metric depends on when a game stops. Series that are equal
    (at 1:1 C3 plays C1's games) are drawn once with both names."""
    rows = frame[(frame["cubes"] == cubes) & (frame["ratio"] == ratio) & (frame["human_pass_time"] == pass_time)
                 & (frame["correction"] == correction)].reset_index(drop=True)
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    x, starts = i1_groups(rows)
    plot_series(ax, x, [
        (f"Eq. 17, {REFERENCE_SET}'s games", rows["eq17_C1_pct"].to_numpy(), "o-"),
        (f"Eq. 17, {MODEL_SET}'s games", rows["eq17_C3_pct"].to_numpy(), "s--"),
        (f"{MODEL_SET}: fewer errors than {REFERENCE_SET}", rows["error_reduction_C3_pct"].to_numpy(), "^-"),
        (f"optimum: fewer errors than {REFERENCE_SET}", rows["error_reduction_optimal_pct"].to_numpy(), "v:"),
    ], starts)
    if len(rows):
        k = int(np.nanargmax(rows["eq17_C3_pct"].to_numpy()))
        _mark_maximum(ax, x[k], rows["eq17_C3_pct"].iloc[k],
                      f"maximum of Eq. 17 (C3): {rows['eq17_C3_pct'].iloc[k]:.1f} % at I1 = {rows['I1'].iloc[k]:g}, "
                      f"I2 = {rows['I2'].iloc[k]:g}")
    ax.axhline(0, color="k", lw=0.5)
    _i1_ticks(ax, rows, x, starts)
    ax.set_ylabel("human-error reduction (%)\n(fewer errors: expected errors per task)", fontsize=9)
    ax.set_title(f"Human-error reduction: Eq. 17 against expected errors per task, {cubes} cubes, t_h/t_r = 1/{ratio:g}, "
                 f"human pass {pass_time:g} s")
    ax.legend(fontsize=8)
    return fig


def write_compare(out: str | Path, comparisons: Sequence[Comparison], adaptive: Sequence[AdaptiveResult] = (),
                  command: str | None = None, figures: bool = True) -> dict:
    """Write the tables, figures and headline.json of ``hrcopt compare`` into ``out``; return
    the headline document (with the list of files written). The folder is written as a whole
    (:func:`hrcopt.files.whole_folder`)."""
    with whole_folder(out) as new:
        return _write_compare(new.path, comparisons, adaptive, command, figures)


def _write_compare(folder: Path, comparisons: Sequence[Comparison], adaptive: Sequence[AdaptiveResult], command: str | None,
                   figures: bool) -> dict:
    frame = comparison_frame(comparisons)
    files = []
    frame.to_csv(folder / "comparison.csv", index=False)
    files.append("comparison.csv")
    gaps = gaps_by_configuration(frame)
    gaps.to_csv(folder / "gaps_by_configuration.csv", index=False)
    files.append("gaps_by_configuration.csv")
    afr = adaptive_frame(adaptive) if adaptive else None
    if afr is not None:
        afr.to_csv(folder / "adaptive.csv", index=False)
        files.append("adaptive.csv")
    if figures:
        for (t, corr) in sorted(set(zip(frame["human_pass_time"], frame["correction"]))):
            suffix = "" if corr == "immediate" else f"_{corr}"
            files.append(_save(gaps_figure(gaps, t, corr), folder / f"gaps_pass{t:g}s{suffix}.png").name)
            for cubes, ratio in TIME_FIGURES:
                if ((frame["cubes"] == cubes) & (frame["ratio"] == ratio)).any():
                    fig = times_figure(frame, afr if corr == "immediate" else None, cubes, ratio, t, corr)
                    files.append(_save(fig, folder / f"times_{cubes}cubes_1to{ratio:g}_pass{t:g}s{suffix}.png").name)
            for cubes, ratio in ERROR_FIGURES:
                if ((frame["cubes"] == cubes) & (frame["ratio"] == ratio)).any() and frame["eq17_C1_pct"].notna().any():
                    fig = errors_figure(frame, cubes, ratio, t, corr)
                    files.append(_save(fig, folder / f"errors_{cubes}cubes_1to{ratio:g}_pass{t:g}s{suffix}.png").name)
    doc = headline_document(comparisons, adaptive, command)
    doc["files"] = files + ["headline.json"]
    (folder / "headline.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return doc
