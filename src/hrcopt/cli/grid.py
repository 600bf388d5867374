"""``hrcopt study-grid`` (the paper's grid study of Sec. 5.4.3 for a scenario file's task:
tables and figures) and ``hrcopt plot`` (one of its tables drawn again with other axes)."""

import typer

from hrcopt.cli.app import app, emit_json, numbers, output_file, output_folder, progress
from hrcopt.cli.scenario import DURATIONS_HELP, _assignments, metric_names, scenario_for_run
from hrcopt.errors import InvalidGameError, ScenarioError

FORMATS = ("png", "svg", "pdf")


def _formats(text: str) -> tuple[str, ...]:
    fmts = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in fmts if f not in FORMATS]
    if bad or not fmts:
        raise InvalidGameError(f"--formats: unknown figure format {bad[0] if bad else text!r}; expected png, svg or pdf")
    return fmts


def _points(text: str, actions: tuple[str, ...]) -> tuple[dict[str, float], ...]:
    """``fasten=0.6,wait=0.3;fasten=0.2,...``: one behaviour per ``;``-separated item (an
    action left out has probability 0)."""
    out = []
    for item in (p.strip() for p in text.split(";") if p.strip()):
        point = {a: 0.0 for a in actions}
        for pair in (x.strip() for x in item.split(",") if x.strip()):
            action, sep, value = pair.partition("=")
            if not sep or action.strip() not in actions:
                raise ScenarioError(f"--points: expected action=probability with an action of {', '.join(actions)}, got {pair!r}")
            try:
                point[action.strip()] = float(value)
            except ValueError:
                raise ScenarioError(f"--points: expected a number for {action.strip()}, got {value.strip()!r}") from None
        if abs(sum(point.values()) - 1.0) > 1e-9 or min(point.values()) < 0:
            raise ScenarioError(f"--points: expected probabilities in [0, 1] that sum to 1, got {item!r}")
        out.append(point)
    if not out:
        raise ScenarioError(f"--points: expected at least one point, got {text!r}")
    return tuple(out)


@app.command("study-grid")
def study_grid(
    scenario: str = typer.Argument(..., help="A scenario file with a [task] table (or the name of a shipped one)."),
    out: str = typer.Option("grid", "--out", help="Output folder (tables, figures, index.md), written as a whole."),
    human: str | None = typer.Option(None, "--human", help="The human whose behaviour is swept (default: the file's "
                                     "[grid].human, else the first human)."),
    step: float | None = typer.Option(None, "--step", help="The grid's step over the human's actions (default 0.1: the "
                                      "paper's 65 points for three actions)."),
    points: str | None = typer.Option(None, "--points", help="The grid's points instead, action=p,...;action=p,... "),
    units: str | None = typer.Option(None, "--units", help="The task's units to study, comma-separated (the puzzle's cubes)."),
    durations: str | None = typer.Option(None, "--durations", help=DURATIONS_HELP + " The durations the scales multiply."),
    scales: str | None = typer.Option(None, "--scales", help="Scales of the robots' durations, comma-separated (the "
                                      "paper's ratios t_r/t_h); default 1."),
    metrics: str | None = typer.Option(None, "--metrics", help="The robots' metric sets, comma-separated, the last the "
                                       "baseline (Eq. 16, 17)."),
    optimal: bool | None = typer.Option(None, "--optimal/--no-optimal", help="Study the optimal robot (Bellman method, "
                                        "Eq. 8, minimum expected time) too (default: yes)."),
    games: int = typer.Option(10_000, "--games", help="Paired games per point."),
    seed: int = typer.Option(1, "--seed", help="Seed (each point is seeded from (seed, units, scale, point index))."),
    exact: bool = typer.Option(False, "--exact", help="The exact evaluation only (no Monte Carlo)."),
    workers: int | None = typer.Option(None, "--workers", help="Run on a local Dask cluster with N worker processes."),
    cluster: str | None = typer.Option(None, "--cluster", help="Run on an existing Dask scheduler (tcp://host:port)."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw the paper's figure types."),
    formats: str = typer.Option("png,svg", "--formats", help="Figure formats, comma-separated."),
    as_json: bool = typer.Option(False, "--json", help="Print what was written as one JSON document."),
) -> None:
    """The paper's grid study (Sec. 5.4.3) for a scenario file's task: a human's behaviour swept over
    a grid, the task's units and the robots' durations, every robot exactly and by paired Monte
    Carlo (standard error, 95 % interval); writes grid.csv, grid.parquet, grid.json, figures and
    index.md."""
    from dataclasses import replace

    from hrcopt.report.grid import write_grid_report
    from hrcopt.scenario.grid import run_grid
    from hrcopt.scenario.model import GridSpec

    output_folder(out, "--out")
    fmts = _formats(formats)
    s = scenario_for_run(scenario)
    spec = s.grid or GridSpec()
    if human is not None:
        spec = replace(spec, human=human)
    if step is not None:
        spec = replace(spec, step=step, points=None)
    if points is not None:
        from hrcopt.scenario.grid import swept_human

        spec = replace(spec, points=_points(points, swept_human(s, spec).action_names))
    if units is not None:
        values = numbers(units, "--units")
        if any(u != int(u) or u < 1 for u in values):
            raise InvalidGameError(f"--units: expected integers >= 1, got {units!r}")
        spec = replace(spec, units=tuple(int(u) for u in values))
    if durations is not None:
        spec = replace(spec, durations=_assignments(durations, "--durations"))
    if scales is not None:
        values = numbers(scales, "--scales")
        if any(k <= 0 for k in values):
            raise InvalidGameError(f"--scales: expected numbers > 0, got {scales!r}")
        spec = replace(spec, scales=values)
    if metrics is not None:
        spec = replace(spec, metrics=tuple(metric_names(metrics) or ()))
    if optimal is not None:
        spec = replace(spec, optimal=optimal)
    study = run_grid(s, spec, None if exact else games, seed, workers, cluster, progress=progress(as_json))
    written = write_grid_report(study, out, figures, fmts)
    if as_json:
        emit_json({"source": s.source, **study.document(),
                   "tables": [str(p) for p in written["tables"]], "figures": [str(p) for p in written["figures"]]})
        return
    _echo_maxima(study)
    typer.echo(f"index: {out.rstrip('/')}/index.md")


def _echo_maxima(study) -> None:  # noqa: ANN001 - a GridStudy
    """Per configuration and robot, the maximum time improvement (Eq. 16) and where it is."""
    kind = "exact" if study.games is None else "mc"
    frame = study.frame
    for config in study.configurations:
        part = frame[(frame["units"] == config.units) & (frame["scale"] == config.scale)]
        for robot in study.robots:
            if robot == study.baseline:
                continue
            rows = part[part["robot"] == robot]
            best = rows.loc[rows[f"{kind}_time_improvement"].idxmax()]
            where = ", ".join(f"P({a}) = {best[f'P({a})']:g}" for a in study.actions)
            typer.echo(f"{config.label}: {robot} against {study.baseline}: max time improvement "
                       f"{best[f'{kind}_time_improvement']:.2f} % at {where} (exact there {best['exact_time_improvement']:.2f} %)")


@app.command("plot")
def plot(
    table: str = typer.Argument(..., help="A grid study's table (grid.csv or grid.parquet)."),
    x: str = typer.Option(..., "--x", help="The column on the x axis (e.g. 'P(wait)', scale, units)."),
    y: str = typer.Option("exact_time_improvement", "--y", help="The column on the y axis (a mc_ column gets its 95 % "
                          "interval as error bars)."),
    colour: str | None = typer.Option(None, "--colour", help="A line per value of this column."),
    facet: str | None = typer.Option(None, "--facet", help="A panel per value of this column."),
    robot: str | None = typer.Option(None, "--robot", help="The robot (metric set, or optimal) whose rows are drawn "
                                     "(default: the first that is not the baseline)."),
    where: str | None = typer.Option(None, "--where", help="Only the rows with these values, column=value,... "
                                     "(e.g. units=3,scale=1)."),
    out: str = typer.Option("plot.png", "--out", help="The figure file (.png, .svg or .pdf)."),
) -> None:
    """Draw a grid study's table again with other axes: y against x, a line per colour value, a panel
    per facet value, the maximum marked with its value."""
    from pathlib import Path

    from hrcopt.files import atomic_write
    from hrcopt.report.grid import plot_table, read_table

    target = output_file(out, "--out")
    fmt = target.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise InvalidGameError(f"--out: expected a file ending in .png, .svg or .pdf, got {out!r}")
    filters: dict[str, float] = {}
    for item in (p.strip() for p in (where or "").split(",") if p.strip()):
        name, sep, value = item.rpartition("=")
        try:
            filters[name.strip()] = float(value)
        except ValueError:
            raise ScenarioError(f"--where: expected column=number, got {item!r}") from None
        if not sep:
            raise ScenarioError(f"--where: expected column=number, got {item!r}")
    fig = plot_table(read_table(table), x, y, colour, facet, robot, filters)
    atomic_write(Path(target), lambda p: fig.savefig(p, format=fmt))
    typer.echo(f"wrote {target}")
