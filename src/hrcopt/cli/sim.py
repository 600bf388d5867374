"""``hrcopt simulate`` (one configuration of Sec. 5.4, or a scenario file's task) and ``hrcopt
reproduce`` (the whole paper: tables, figures, summary)."""

import typer

from hrcopt.cli.app import (
    I1_HELP,
    I2_HELP,
    START_HELP,
    app,
    assembly_model,
    emit_json,
    info,
    json_object,
    output_folder,
    progress,
)
from hrcopt.cli.scenario import (
    BEHAVIOUR_HELP,
    DURATIONS_HELP,
    ITERATION_TIME_HELP,
    POLICY_HELP,
    TASK_SCENARIO_HELP,
    UNITS_HELP,
    echo_simulation,
    figure_text,
    given_options,
    metric_names,
    read_policies,
    refuse_options,
    scenario_for_run,
)
from hrcopt.errors import InvalidProbabilityError

PUZZLE_OPTIONS = ("cubes", "ratio", "human_time", "robot_time", "i1", "i2", "model")
SCENARIO_OPTIONS = ("metrics", "units", "durations", "behaviour", "iteration_time", "weights", "policy", "start")
SIM_METRICS_HELP = ("Scenario file: the robots' metric sets, comma-separated, the last one the baseline every other is "
                    "compared with (Eq. 16, 17); default: the file's metric set and its [simulation] baseline, if any.")
SIM_WEIGHTS_HELP = ("Scenario file: the metric sets with these weights, metric=eps,... (MetricSet.with_weights, Eq. 7); "
                    "a weight on a metric no term of a set reads is refused.")

HUMAN_TIME_HELP = "Human durations g,w,b in seconds (overrides --ratio; one number t means t,0,t)."
ROBOT_TIME_HELP = "Robot durations g,w,c in seconds (overrides --ratio; one number t means t,0,t)."


def _configuration(cubes: int, ratio: float, human_time: str | None, robot_time: str | None):
    from hrcopt.tasks.assembly.sweep import Configuration
    from hrcopt.tasks.assembly import Durations, check_cubes

    check_cubes(cubes)
    if human_time is None and robot_time is None:
        return Configuration.from_ratio(cubes, ratio)
    base = Durations.from_ratio(ratio)
    human = human_time.split(",") if human_time is not None else base.human
    robot = robot_time.split(",") if robot_time is not None else base.robot
    return Configuration(cubes, Durations(human, robot))


@app.command()
def simulate(
    ctx: typer.Context,
    scenario: str | None = typer.Argument(None, help=TASK_SCENARIO_HELP),
    cubes: int = typer.Option(4, "--cubes", help="Cubes of the puzzle (>= 1)."),
    ratio: float = typer.Option(5.0, "--ratio", help="t_r / t_h: the robot's g and c take 15*ratio s, the human's 15 s."),
    games: int = typer.Option(10_000, "--games", help="Paired games per (I1, I2) point (per robot for a scenario file)."),
    seed: int = typer.Option(1, "--seed", help="Seed (each point is seeded from (seed, cubes, durations, index))."),
    exact: bool = typer.Option(False, "--exact", help="Exact evaluation (no sampling): min and max are null."),
    human_time: str | None = typer.Option(None, "--human-time", help=HUMAN_TIME_HELP),
    robot_time: str | None = typer.Option(None, "--robot-time", help=ROBOT_TIME_HELP),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " Only this human model (with --i2)."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " Only this human model (with --i1)."),
    model: str | None = typer.Option(None, "--model", help="Only the human of this human-model file (its population's mean)."),
    metrics: str | None = typer.Option(None, "--metrics", help=SIM_METRICS_HELP),
    units: int | None = typer.Option(None, "--units", help=UNITS_HELP),
    durations: str | None = typer.Option(None, "--durations", help=DURATIONS_HELP),
    behaviour: str | None = typer.Option(None, "--behaviour", help=BEHAVIOUR_HELP),
    iteration_time: float | None = typer.Option(None, "--iteration-time", help=ITERATION_TIME_HELP),
    weights: str | None = typer.Option(None, "--weights", help=SIM_WEIGHTS_HELP),
    policy: list[str] | None = typer.Option(None, "--policy", help="Scenario file: " + POLICY_HELP + " The robots are "
                                            "the policies, then --metrics (default: the file's metric set)."),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """One configuration (cubes, durations): C3 against C1 on the paper's 65 human models (Sec. 5.4);
    or, given a scenario file, its task: the paired Monte Carlo (mean, standard error and 95 % interval
    of every figure) or the --exact evaluation of any number of its robots."""
    if scenario is not None:
        refuse_options(ctx, PUZZLE_OPTIONS, "an option of a scenario file (--units, --durations, --behaviour, ...): "
                       "the puzzle's options do not apply to a scenario file")
        _simulate_scenario(ctx, scenario, games, seed, exact, metrics, units, durations, behaviour, iteration_time,
                           weights, as_json, policy, start)
        return
    refuse_options(ctx, SCENARIO_OPTIONS, "a scenario file (hrcopt simulate SCENARIO.toml ...) for this option")
    from hrcopt.tasks.assembly import HumanModel
    from hrcopt.tasks.assembly.tables import ESTIMATED_FIGURES, published_table, text_grid
    from hrcopt.sim.engine import check_games
    from hrcopt.tasks.assembly.sweep import run_sweep

    config = _configuration(cubes, ratio, human_time, robot_time)
    if not exact:
        check_games(games)
    models = None
    if i1 is not None or i2 is not None:
        if i1 is None or i2 is None:
            raise InvalidProbabilityError("give both --i1 and --i2 (probabilities in [0, 1], I1 + I2 <= 1) or neither")
        models = [HumanModel(i1, i2)]
    if model is not None:
        if models is not None:
            raise InvalidProbabilityError("give --model FILE or --i1 and --i2, not both")
        models = [assembly_model(model)]
    result = run_sweep([config], models=models, games=games, seed=seed, exact=exact, progress=progress(as_json),
                       estimates=not exact)
    rows = result[config]
    if as_json:
        emit_json({
            "cubes": config.cubes, "ratio": config.ratio,
            "human_time": list(config.durations.human), "robot_time": list(config.durations.robot),
            "games": None if exact else games, "seed": None if exact else seed, "exact": exact,
            "rows": [r.row() for r in rows],
        })
        return
    mode = "exact" if exact else f"{games} paired games, seed {seed}"
    typer.echo(f"{config.label} ({mode})")
    typer.echo(text_grid(published_table(rows)), nl=False)
    if not exact:
        typer.echo("Monte Carlo figures with their standard error and 95 % interval (Eq. 16 by the delta method on the pairs):")
        for r in rows:
            row = r.row()
            figures = ", ".join(f"{label} {figure_text(row, key, row[key], 2, unit)}" for key, label, unit in ESTIMATED_FIGURES)
            typer.echo(f"  I1 {r.i1:g}, I2 {r.i2:g}: {figures}")


def _simulate_scenario(ctx: typer.Context, path: str, games: int, seed: int, exact: bool, metrics: str | None,
                       units: int | None, durations: str | None, behaviour: str | None, iteration_time: float | None,
                       weights: str | None, as_json: bool, policy: list[str] | None = None,
                       start: str | None = None) -> None:
    """``hrcopt simulate SCENARIO.toml``: the paired Monte Carlo (Sec. 5.4.4) of the file's robots
    (and the policies given), each against the last (the baseline), through the generic engine."""
    from hrcopt.metrics import parse_weights

    s = scenario_for_run(path, units, durations, behaviour, iteration_time)
    policies = read_policies(s, policy)
    names = metric_names(metrics)
    if names is None and policies:
        names = [s.metrics]
    if names is None:
        names = [s.metrics] + ([s.simulation.baseline] if s.simulation is not None else [])
        if s.simulation is not None:
            given = given_options(ctx, ("games", "seed"))  # else the file's [simulation] says
            games = games if "--games" in given else s.simulation.games
            seed = seed if "--seed" in given else s.simulation.seed
    if not exact:
        from hrcopt.sim.engine import check_games

        check_games(games)
    sets = [s.metric_set(n) for n in names]
    from hrcopt.scenario import simulation_document
    from hrcopt.scenario.documents import weighted

    if weights is not None:
        eps = parse_weights(weights, s)
        sets = [weighted(s, m, eps) for m in sets]

    doc = simulation_document(s, [*policies, *sets], games, seed, exact, start=json_object(start, "--start", '{"done": 1}'))
    if as_json:
        emit_json({"source": s.source, **doc})
        return
    echo_simulation(s, doc)


@app.command()
def reproduce(
    out: str = typer.Option("results", "--out", help="Output folder (created if needed)."),
    games: int = typer.Option(10_000, "--games", help="Paired games per point."),
    seed: int = typer.Option(1, "--seed", help="Seed of the whole sweep."),
    workers: int | None = typer.Option(None, "--workers", help="Run on a local Dask cluster with N worker processes."),
    cluster: str | None = typer.Option(None, "--cluster", help="Run on an existing Dask scheduler (tcp://host:port)."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw the paper's Figures 7, 8, S2 and S3."),
    authors_figures: bool = typer.Option(False, "--authors-figures",
                                         help="Also draw the six figures of every configuration (144 more, about 4x the time)."),
    formats: str = typer.Option("png,svg", "--formats", help="Figure formats, comma-separated."),
) -> None:
    """The paper's simulations: 24 configurations x 65 models, tables, figures, summary.json, index.md."""
    from hrcopt.errors import InvalidGameError
    from hrcopt.tasks.assembly.paper import reproduce as run
    from hrcopt.sim.engine import check_games

    output_folder(out, "--out")
    check_games(games)
    fmts = tuple(f.strip().lower() for f in formats.split(",") if f.strip())
    bad = [f for f in fmts if f not in ("png", "svg", "pdf")]
    if bad or not fmts:
        raise InvalidGameError(f"unknown figure format {bad[0] if bad else formats!r}; expected png, svg or pdf")
    summary = run(out, games=games, seed=seed, workers=workers, cluster=cluster, figures=figures,
                  authors_figures=authors_figures, formats=fmts, progress=progress(), log=info)
    def paper(value: float | None) -> str:
        return f"paper {value:g} %" if value is not None else "not in the paper"

    for h in summary["headlines"]:
        if h["paper_max_time_improvement"] is not None or h["paper_max_human_error_reduction"] is not None:
            typer.echo(f"{h['configuration']}: max time improvement {h['max_time_improvement']:.2f} % "
                       f"({paper(h['paper_max_time_improvement'])}), max human-error reduction "
                       f"{h['max_human_error_reduction']:.2f} % ({paper(h['paper_max_human_error_reduction'])})")
    typer.echo(f"index: {out.rstrip('/')}/index.md")
