"""Tables and figures of a grid study (:mod:`hrcopt.scenario.grid`, Sec. 5.4.3) for any task:
the long table as CSV and Parquet, what ran as ``grid.json``, the paper's figure types per
configuration and robot (Figures 6-8: the time improvement of Eq. 16 and the human-error
reduction of Eq. 17 over the grid, one line per value of the swept human's first action, the
maximum marked with its value and, for a Monte Carlo maximum, the exact value there; drawn by
the puzzle's own :func:`~hrcopt.tasks.assembly.figures.lines_figure`), an ``index.md``; and
:func:`plot_table`, any of these tables drawn again with other axes. Nothing here recomputes
a result."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hrcopt.errors import ScenarioError
from hrcopt.files import atomic_write, whole_folder
from hrcopt.scenario.grid import GridConfiguration, GridStudy, probability_column
from hrcopt.sim.result import PointResult

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["FIGURE_QUANTITIES", "grid_figure", "grid_points_of", "plot_table", "read_table", "write_grid_report"]

#: The paper's figure types of a grid study: quantity -> (what it is, the y axis).
FIGURE_QUANTITIES = {
    "time_improvement": ("Time improvement (Eq. 16)", "Percentage of the time improvement"),
    "human_error_reduction": ("Human-error reduction (Eq. 17)", "Percentage of human errors reduction"),
}


def _number(value: Any) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)


def grid_points_of(study: GridStudy, frame: pd.DataFrame, robot: str, kind: str) -> list[PointResult]:
    """One configuration's rows of ``robot`` as :class:`~hrcopt.sim.result.PointResult` (the
    robot in C3's place, the baseline in C1's; I1, I2 the probabilities of the swept human's
    first two actions), ``kind`` "exact" or "mc" (the Monte Carlo's figures)."""
    first, second = (probability_column(a) for a in study.actions[:2])
    mine = frame[frame["robot"] == robot].sort_values("point")
    theirs = frame[frame["robot"] == study.baseline].set_index("point")
    points = []
    for _, r in mine.iterrows():
        base = theirs.loc[r["point"]]
        exact = kind == "exact"
        points.append(PointResult(
            float(r[first]), float(r[second]), None if exact else int(r["games"]),
            float(r[f"{kind}_mean"]), float(base[f"{kind}_mean"]), float(r[f"{kind}_std"]), float(base[f"{kind}_std"]),
            None if exact else float(r["mc_min"]), None if exact else float(r["mc_max"]),
            None if exact else float(base["mc_min"]), None if exact else float(base["mc_max"]),
            float(r[f"{kind}_time_improvement"]), _number(r[f"{kind}_human_error_reduction"]) or 0.0,
            float(r[f"{kind}_error_ratio"])))
    return points


def grid_figure(study: GridStudy, config: GridConfiguration, robot: str, quantity: str) -> Figure:
    """The paper's figure type of ``quantity`` (a key of :data:`FIGURE_QUANTITIES`) for one
    configuration and robot against the baseline: the Monte Carlo points (the exact ones for an
    exact study), the maximum marked with its value and, for a Monte Carlo maximum, the exact
    value there."""
    from hrcopt.tasks.assembly.figures import lines_figure

    names = [probability_column(a) for a in study.actions]
    kind = "exact" if study.games is None else "mc"
    frame = study.frame[(study.frame["units"] == config.units) & (study.frame["scale"] == config.scale)]
    points = grid_points_of(study, frame, robot, kind)
    exact = None if kind == "exact" else grid_points_of(study, frame, robot, "exact")
    what, ylabel = FIGURE_QUANTITIES[quantity]
    shown = "the exact evaluation" if kind == "exact" else f"{study.games} paired games a point"
    title = f"{what}: {robot} against {study.baseline}\n{study.scenario}, {config.label} ({shown})"
    return lines_figure(points, quantity, title, ylabel=ylabel, exact=exact, names=names, colour_label=f"{names[0]} of the line")


def _figures(study: GridStudy, folder: Path, formats: Sequence[str]) -> dict[str, dict[str, Path]]:
    """The paper's figure types per configuration, robot and quantity (a human of three
    actions: I1, I2 and the rest give every point; Eq. 17 only where I3 is known)."""
    from hrcopt.tasks.assembly.figures import write_figure

    out: dict[str, dict[str, Path]] = {}
    for config in study.configurations:
        known = not study.frame["error_probability"].isna().any()
        for robot in study.robots:
            if robot == study.baseline:
                continue
            for quantity in FIGURE_QUANTITIES:
                if quantity == "human_error_reduction" and not known:
                    continue
                stem = f"{config.slug}_{robot}_{quantity}"
                out[stem] = write_figure(grid_figure(study, config, robot, quantity), folder, stem, formats)
    return out


def write_grid_report(study: GridStudy, out: str | Path, figures: bool = True,
                      formats: Sequence[str] = ("png", "svg")) -> dict[str, Any]:
    """Write ``grid.csv``, ``grid.parquet``, ``grid.json`` and (``figures``, for a human of three
    actions) the figures into ``out`` as a whole (:func:`hrcopt.files.whole_folder`), and an
    ``index.md``; return the paths written."""
    with whole_folder(out) as new:
        written = _write(study, new.path, figures, formats)
    return {k: new.final(v) if isinstance(v, list) else v for k, v in written.items()} | {"folder": new.target}


def _write(study: GridStudy, root: Path, figures: bool, formats: Sequence[str]) -> dict[str, Any]:
    frame = study.frame
    tables = [atomic_write(root / "grid.csv", lambda p: frame.to_csv(p, index=False)),
              atomic_write(root / "grid.parquet", lambda p: frame.to_parquet(p, index=False))]
    document = study.document()
    tables.append(atomic_write(root / "grid.json", lambda p: p.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")))
    drawn: dict[str, dict[str, Path]] = {}
    note = ""
    if figures and len(study.actions) == 3:
        drawn = _figures(study, root / "figures", formats)
    elif figures:
        note = (f"No figure: {study.human!r} has {len(study.actions)} actions; the paper's figures need three (I1, I2 and "
                "the rest give a point). `hrcopt plot grid.csv --x ... --colour ...` draws the table.")
    lines = [f"# Grid study of {study.scenario}", "",
             f"Human swept: {study.human} ({', '.join(study.actions)}); robots: {', '.join(study.robots)}; baseline "
             f"{study.baseline}; " + ("exact evaluation only." if study.games is None else
                                       f"exact evaluation and {study.games} paired games a point, seed {study.seed}."),
             "", "Tables: [grid.csv](grid.csv) · [grid.parquet](grid.parquet) · [grid.json](grid.json)", ""]
    if note:
        lines += [note, ""]
    for stem, files in drawn.items():
        lines.append(f"- {stem}: " + " · ".join(f"[{fmt.upper()}]({p.relative_to(root).as_posix()})" for fmt, p in files.items()))
    index = atomic_write(root / "index.md", lambda p: p.write_text("\n".join(lines) + "\n", encoding="utf-8"))
    return {"tables": tables, "figures": [p for files in drawn.values() for p in files.values()], "index": [index]}


# -- hrcopt plot ---------------------------------------------------------------------------------
def read_table(path: str | Path) -> pd.DataFrame:
    """A grid study's table, CSV or Parquet (by its suffix)."""
    import pandas as pd

    path = Path(path)
    if path.suffix not in (".csv", ".parquet"):
        raise ScenarioError(f"{path}: expected a table of a grid study, grid.csv or grid.parquet, got the suffix {path.suffix!r}")
    try:
        return pd.read_csv(path) if path.suffix == ".csv" else pd.read_parquet(path)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the table ({exc.strerror or exc})") from None


def _column(frame: pd.DataFrame, name: str | None, option: str) -> str | None:
    if name is not None and name not in frame.columns:
        raise ScenarioError(f"{option}: expected a column of the table ({', '.join(frame.columns)}), got {name!r}")
    return name


def plot_table(frame: pd.DataFrame, x: str, y: str, colour: str | None = None, facet: str | None = None,
               robot: str | None = None, where: Mapping[str, float] | None = None, title: str | None = None) -> Figure:
    """``y`` against ``x``, a line per value of ``colour`` (on a sequential colour map with its
    colour bar), a panel per value of ``facet``, the rows of ``robot`` only (default: the
    first robot that is not the baseline; every robot when ``colour`` or ``facet`` is the robot)
    and those whose columns equal ``where``'s values; a
    Monte Carlo column with its 95 % interval (``mc_..._ci_low``/``_ci_high``) gets it as error
    bars. Each panel's maximum is marked with a star and its value."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from hrcopt.tasks.assembly.figures import MAXIMUM, MAXIMUM_BOX, place_clear_of_points

    for name, option in ((x, "--x"), (y, "--y"), (colour, "--colour"), (facet, "--facet")):
        _column(frame, name, option)
    rows = frame
    if "robot" in frame.columns and "robot" not in (colour, facet):
        robots = list(dict.fromkeys(frame["robot"]))
        others = [r for r in robots if "baseline" not in frame.columns or r not in set(frame["baseline"])]
        chosen = robot or (others or robots)[0]
        if chosen not in robots:
            raise ScenarioError(f"--robot: expected a robot of the table ({', '.join(robots)}), got {chosen!r}")
        rows = rows[rows["robot"] == chosen]
    for name, value in dict(where or {}).items():
        _column(frame, name, "--where")
        rows = rows[(rows[name] - value).abs() < 1e-9]
    if rows.empty or rows[y].isna().all():
        raise ScenarioError(f"the rows chosen have no value of {y!r}; expected a robot, --where and a column with values")
    panels = list(dict.fromkeys(rows[facet])) if facet else [None]
    fig = Figure(figsize=(min(6 + 5 * (len(panels) - 1), 20), 5), dpi=100)
    # a fixed layout (the maximum's box is placed clear of the points, which needs the axes where they stay)
    fig.subplots_adjust(left=0.12 / len(panels) ** 0.5, right=0.86 if colour else 0.96, bottom=0.12, top=0.86, wspace=0.08)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(panels), squeeze=False, sharey=True)[0]
    low_high = (f"{y.removesuffix('_se')}_ci_low", f"{y.removesuffix('_se')}_ci_high")
    bars = all(c in rows.columns for c in low_high) and y.startswith("mc_")
    values = sorted(set(rows[colour].dropna())) if colour else []
    norm = Normalize(min(values, default=0.0), max(values, default=1.0) if len(values) > 1 else min(values, default=0.0) + 1.0)
    cmap = colormaps["viridis"]
    boxes = []
    for ax, panel in zip(axes, panels):
        part = rows if facet is None else rows[rows[facet] == panel]
        groups: list[tuple[Any, pd.DataFrame]] = [(v, part[part[colour] == v]) for v in values] if colour else [(None, part)]
        for value, line in groups:
            line = line.dropna(subset=[y]).sort_values(x)
            if line.empty:
                continue
            kwargs = {"color": cmap(norm(value)) if colour else "#1f77b4", "marker": "o", "markersize": 4}
            if bars:
                ax.errorbar(line[x], line[y], yerr=[line[y] - line[low_high[0]], line[low_high[1]] - line[y]], capsize=2,
                            **kwargs)
            else:
                ax.plot(line[x], line[y], "-", **kwargs)
        best = part.loc[part[y].idxmax()]
        ax.plot([best[x]], [best[y]], "*", color="#d62728", markeredgecolor="k", markersize=16, zorder=5, gid=MAXIMUM)
        at = f"{x} = {best[x]:g}" + (f", {colour} = {best[colour]:g}" if colour else "")
        box = ax.annotate(f"maximum {best[y]:.4g}\n{at}", xy=(best[x], best[y]), xytext=(0.5, 0.5), textcoords="axes fraction",
                          ha="left", va="top", fontsize=9, arrowprops={"arrowstyle": "->", "shrinkB": 9}, gid=MAXIMUM_BOX,
                          bbox={"boxstyle": "round", "fc": "white", "ec": "0.6"}, zorder=7)
        boxes.append((ax, box))
        ax.grid(True)
        ax.set_xlabel(x)
        if facet is not None:
            ax.set_title(f"{facet} = {panel:g}" if isinstance(panel, (int, float)) else f"{facet} = {panel}", fontsize=10)
    axes[0].set_ylabel(y + (" (95 % interval)" if bars else ""))
    if colour:
        fig.colorbar(ScalarMappable(norm, cmap), cax=fig.add_axes((0.88, 0.12, 0.015, 0.74))).set_label(colour)
    for ax, box in boxes:
        ax.autoscale_view()  # the limits the points are drawn at, before the box is placed clear of them
        place_clear_of_points(fig, ax, box)
    chosen_label = ""
    if "robot" in rows and rows["robot"].nunique() == 1:
        chosen_label = f" ({rows['robot'].iloc[0]}" + (f" against {rows['baseline'].iloc[0]})" if "baseline" in rows else ")")
    fig.suptitle(title or f"{y} against {x}{chosen_label}")
    return fig
