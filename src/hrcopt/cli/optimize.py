"""``hrcopt optimize`` (the optimal robot for one human, with C1's, C2's and C3's exact times)
and ``hrcopt compare`` (C1, C3, the optimum and the adaptive robot over the paper's grid); both
also take a scenario file, whose task they solve and compare exactly through the generic engine
(with a weight sweep: ``--weights`` repeated)."""

import shlex
import sys

import typer

from hrcopt.cli.app import (
    I1_HELP,
    I2_HELP,
    START_HELP,
    app,
    assembly_model,
    emit_json,
    human_model_file,
    info,
    json_object,
    numbers,
    output_folder,
)
from hrcopt.cli.scenario import (
    BEHAVIOUR_HELP,
    DURATIONS_HELP,
    ITERATION_TIME_HELP,
    POLICY_HELP,
    TASK_SCENARIO_HELP,
    UNITS_HELP,
    echo_robots,
    echo_ties,
    figure_text,
    metric_names,
    objective_label,
    read_policies,
    refuse_options,
    scenario_for_run,
    start_label,
    state_label,
)
from hrcopt.errors import InvalidGameError

CORRECTION_HELP = ("When a wrong cube goes: 'immediate' (the robot's next action corrects it, as C1-C3 do) or "
                   "'deferred' (any time before completion, under Board's rules).")
WEIGHT_HELP = ("What the robot minimises, metric=eps,... (eps in [0, 1], Eq. 7), metrics of the catalogue that add up "
               "over iterations: time_to_completion (or time), number_of_human_errors (or human_errors), "
               "number_of_robot_errors, number_of_actions, effort, human_idle_time. Default: time=1. With a scenario file, "
               "repeat it for a weight sweep.")
COMPARE_WEIGHTS_HELP = ("Scenario file: every metric set with these weights (MetricSet.with_weights, Eq. 7), which are also "
                        "the objective every robot is measured by and the optimum minimises; metric=eps,...; repeat it for "
                        "a weight sweep; a weight on a metric no term of a set reads is refused. Default: the metric sets "
                        "as written, objective time=1.")
COMPARE_METRICS_HELP = ("Scenario file: the robots to compare, comma-separated metric set names and 'optimal' (the Bellman "
                        "method's robot). Default: every metric set of the file and optimal.")
SCENARIO_PARAMETERS = ("units", "durations", "behaviour", "iteration_time", "start")


@app.command()
def optimize(
    ctx: typer.Context,
    scenario: str | None = typer.Argument(None, help=TASK_SCENARIO_HELP),
    cubes: int | None = typer.Option(None, "--cubes", help="Cubes of the puzzle (>= 1); required for the puzzle."),
    ratio: float | None = typer.Option(None, "--ratio", help="t_r / t_h: the robot's g and c take 15*ratio s, the human's 15 s; "
                                       "required for the puzzle."),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " Required for the puzzle."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " Required for the puzzle (or --model)."),
    model_file: str | None = typer.Option(None, "--model", help="A human-model file (hrcopt study fit): the human is its "
                                                               "population's mean, instead of --i1 --i2."),
    human_pass_time: float = typer.Option(0.0, "--human-pass-time", help="Seconds of a human pass (0 in Sec. 5.4; the real experiment's turn: 20)."),
    robot_pass_time: float = typer.Option(0.0, "--robot-pass-time", help="Seconds of a robot pass (0 in Sec. 5.4; Nao saying it passes: 20)."),
    human_time: float = typer.Option(15.0, "--human-time", help="Seconds of the human's g and b (15 in Sec. 5.4, 20 in Sec. 5.3)."),
    correction: str = typer.Option("immediate", "--correction", help=CORRECTION_HELP),
    weights: list[str] | None = typer.Option(None, "--weights", help=WEIGHT_HELP),
    units: int | None = typer.Option(None, "--units", help=UNITS_HELP),
    durations: str | None = typer.Option(None, "--durations", help=DURATIONS_HELP),
    behaviour: str | None = typer.Option(None, "--behaviour", help=BEHAVIOUR_HELP),
    iteration_time: float | None = typer.Option(None, "--iteration-time", help=ITERATION_TIME_HELP),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document (a list of them for a weight sweep)."),
) -> None:
    """The optimal robot policy (Eq. 8 on the assembly task, or on a scenario file's task): its
    reaction in each state, and the exact expected time of C1, C2, C3 (the file's metric sets) and
    the optimum."""
    if scenario is not None:
        refuse_options(ctx, ("cubes", "ratio", "i1", "i2", "model_file", "human_pass_time", "robot_pass_time", "human_time",
                             "correction"),
                       "an option of a scenario file (--units, --durations, --behaviour, ...): the puzzle's options do "
                       "not apply to a scenario file")
        _optimize_scenario(scenario, weights, units, durations, behaviour, iteration_time, start, as_json)
        return
    refuse_options(ctx, SCENARIO_PARAMETERS, "a scenario file (hrcopt optimize SCENARIO.toml ...) for this option")
    fitted = None
    if model_file is not None:
        refuse_options(ctx, ("i1", "i2"), "--model FILE or --i1 and --i2, not both")
        fitted = assembly_model(model_file)
        i1, i2 = fitted.i1, fitted.i2
    for value, option, what in ((cubes, "--cubes", "the puzzle's size (an integer >= 1)"), (ratio, "--ratio", "t_r / t_h"),
                                (i1, "--i1", "I1 = P(g) (or --model FILE)"), (i2, "--i2", "I2 = P(w) (or --model FILE)")):
        if value is None:
            raise InvalidGameError(f"{option}: expected {what} for the puzzle, or a scenario file (hrcopt optimize SCENARIO.toml)")
    if weights is not None and len(weights) > 1:
        raise InvalidGameError("--weights: expected one objective for the puzzle (a weight sweep takes a scenario file)")
    weights = weights[0] if weights else None
    from hrcopt.metrics import parse_weights
    from hrcopt.sim.optimal import TIME
    from hrcopt.tasks.assembly import Durations, HumanModel
    from hrcopt.tasks.assembly.compare import compare_point

    model = HumanModel(i1, i2) if fitted is None else fitted
    objective = parse_weights(weights) if weights is not None else dict(TIME)
    durations = Durations.from_ratio(ratio, human_time).with_passes(human_pass_time, robot_pass_time)
    point = compare_point(cubes, durations, model, objective, correction)
    best, results, names, gap = point.optimal, point.results, list(point.results), point.gap
    rows = [{"cubes_placed": r["state"].placed, "wrong_cube": r["state"].wrong, "human_action": r["observed"]["human"],
             "robot_action": r["action"]} for r in best.decision_points()]
    if as_json:
        emit_json({
            "cubes": cubes, "ratio": ratio, "I1": model.i1, "I2": model.i2, "I3": round(model.i3, 12),
            "human_time": list(durations.human), "robot_time": list(durations.robot),
            "correction": correction, "objective": dict(best.weights),
            "policy": rows,
            "expected_time": {k: results[k].mean for k in names},
            "std_time": {k: results[k].std for k in names},
            "expected_human_errors": {k: results[k].measures["number_of_human_errors"] for k in names},
            "expected_cost": best.expected_cost,
            "gap_C3_optimal_pct": gap,
            "c3_reactions": point.model_set_reactions,
            "bellman_residual": best.residual,
        })
        return
    label = " + ".join(f"{eps:g}*{name}" for name, eps in best.weights.items())
    typer.echo(f"{cubes} cubes, t_h/t_r = 1/{ratio:g}, human pass {durations.human[1]:g} s, robot pass {durations.robot[1]:g} s; "
               f"I1={model.i1:g} I2={model.i2:g} I3={model.i3:g}; objective {label}; corrections {correction}")
    typer.echo("optimal policy (state at the human's turn -> robot reaction to g / w / b):")
    by_state: dict[tuple[int, bool], dict[str, str]] = {}
    for r in rows:
        by_state.setdefault((r["cubes_placed"], r["wrong_cube"]), {})[r["human_action"]] = r["robot_action"]
    for (placed, wrong), reactions in sorted(by_state.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        cells = " / ".join(f"{h}->{reactions[h]}" if h in reactions else f"{h}: done" for h in "gwb")
        typer.echo(f"  placed {placed}{', wrong cube on board' if wrong else ''}: {cells}")
    typer.echo(f"C3 chose {point.model_set_reactions} (Eq. 15)")
    for name in names:
        r = results[name]
        typer.echo(f"  {name:8s} expected time {r.mean:10.3f} s (std {r.std:9.3f}), "
                   f"expected human errors {r.measures['number_of_human_errors']:.4f}")
    typer.echo(f"gap C3 -> optimum: {gap:.2f} %")


@app.command()
def compare(
    ctx: typer.Context,
    scenario: str | None = typer.Argument(None, help=TASK_SCENARIO_HELP),
    out: str | None = typer.Option(None, "--out", help="Output folder (created if needed; default compare; with --json, none "
                                                       "unless given)."),
    games: int = typer.Option(500, "--games", help="Monte Carlo games per point for the adaptive robot."),
    seed: int = typer.Option(1, "--seed", help="Seed of the adaptive robot's games."),
    pass_times: str = typer.Option("0,15", "--pass-times", help="Human pass durations to compare, comma-separated seconds."),
    cubes: str = typer.Option("2,3,4,5", "--cubes", help="Puzzle sizes, comma-separated (the paper's: 2,3,4,5)."),
    ratios: str = typer.Option("1,1.5,2,3,4,5", "--ratios", help="t_r/t_h ratios, comma-separated (the paper's)."),
    correction: str = typer.Option("immediate", "--correction", help=CORRECTION_HELP + " 'both' runs both."),
    planner: str = typer.Option("optimal", "--planner", help="The adaptive robot's planner: optimal, C3 or both."),
    prior: str = typer.Option("1,1,1", "--prior", help="Dirichlet prior alpha_g,alpha_w,alpha_b of the adaptive robot."),
    model_file: str | None = typer.Option(None, "--model", help="A human-model file (hrcopt study fit): the adaptive robot's "
                                                               "prior is its population, instead of --prior."),
    adaptive: bool = typer.Option(True, "--adaptive/--no-adaptive", help="Run the adaptive robot (Monte Carlo)."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw the figures (PNG)."),
    metrics: str | None = typer.Option(None, "--metrics", help=COMPARE_METRICS_HELP),
    weights: list[str] | None = typer.Option(None, "--weights", help=COMPARE_WEIGHTS_HELP),
    units: int | None = typer.Option(None, "--units", help=UNITS_HELP),
    durations: str | None = typer.Option(None, "--durations", help=DURATIONS_HELP),
    behaviour: str | None = typer.Option(None, "--behaviour", help=BEHAVIOUR_HELP),
    iteration_time: float | None = typer.Option(None, "--iteration-time", help=ITERATION_TIME_HELP),
    policy: list[str] | None = typer.Option(None, "--policy", help="Scenario file: " + POLICY_HELP),
    start: str | None = typer.Option(None, "--start", help=START_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the headline as one JSON document."),
) -> None:
    """C1, C3, the optimum (exact) and the adaptive robot (Monte Carlo) over the paper's grid:
    tables, figures and the largest and mean gap of C3 to the optimum per pass time. Given a
    scenario file: its robots (--metrics A,B[,optimal]) compared exactly, for each --weights."""
    if scenario is not None:
        refuse_options(ctx, ("out", "games", "seed", "pass_times", "cubes", "ratios", "correction", "planner", "prior",
                             "model_file", "adaptive", "figures"),
                       "an option of a scenario file (--metrics, --weights, --units, ...): the puzzle's grid options do "
                       "not apply to a scenario file")
        _compare_scenario(scenario, metrics, weights, units, durations, behaviour, iteration_time, as_json, policy, start)
        return
    refuse_options(ctx, ("metrics", "weights", "policy", *SCENARIO_PARAMETERS),
                   "a scenario file (hrcopt compare SCENARIO.toml ...) for this option")
    from hrcopt.humans.bayesian import DirichletHuman
    from hrcopt.report.compare import headline_document, write_compare
    from hrcopt.tasks.assembly.compare import PLANNERS, adaptive_grid, compare_grid
    from hrcopt.sim.engine import check_games
    from hrcopt.tasks.assembly import CORRECTIONS

    if out is None and not as_json:
        out = "compare"
    if out is not None:
        output_folder(out, "--out")
    check_games(games)
    times = numbers(pass_times, "--pass-times")
    sizes = tuple(int(c) for c in numbers(cubes, "--cubes"))
    ks = numbers(ratios, "--ratios")
    corrections = CORRECTIONS if correction == "both" else (correction,)
    planners = PLANNERS if planner == "both" else (planner,)
    if model_file is not None:
        refuse_options(ctx, ("prior",), "--model FILE or --prior, not both")
        assembly_model(model_file)
        belief = human_model_file(model_file).prior()
    else:
        belief = DirichletHuman(numbers(prior, "--prior"))
    comparisons = []
    for corr in corrections:
        comparisons += compare_grid(sizes, ks, times, corr)
        info(f"exact comparison done ({corr} corrections)")
    results = []
    if adaptive:
        for p in planners:
            results += adaptive_grid(sizes, ks, times, p, belief, games, seed, log=info)
    command = "hrcopt " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["compare"] else None
    doc = {**headline_document(comparisons, results, command), "files": []} if out is None else \
        write_compare(out, comparisons, results, command, figures)
    if as_json:
        emit_json(doc)
        return
    for g in doc["gaps"]:
        w = g["largest_at"]
        typer.echo(f"{g['human_pass_time']:g} s passes ({g['correction']} corrections): largest gap C3 -> optimum "
                   f"{g['largest_gap_pct']:.2f} % ({w['cubes']} cubes, 1:{w['ratio']:g}, I1={w['I1']:g}, I2={w['I2']:g}: "
                   f"{w['time_C3']:.1f} s -> {w['time_optimal']:.1f} s), mean {g['mean_gap_pct']:.2f} % over {g['points']} "
                   f"points, {g['points_improved']} improved")
    for a in doc.get("adaptive", []):
        typer.echo(f"adaptive {a['planner']} ({a['human_pass_time']:g} s passes, {a['games']} games per point, "
                   f"{a['points']} points): mean regret {figure_text(a, 'mean_regret_s', a['mean_regret_s'], 2, ' s')}, "
                   f"mean relative regret {figure_text(a, 'mean_relative_regret_pct', a['mean_relative_regret_pct'], 2, ' %')}, "
                   f"largest {figure_text(a, 'largest_relative_regret_pct', a['largest_relative_regret_pct'], 2, ' %')}")
    typer.echo(f"tables and figures: {str(out).rstrip('/')}/")


@app.command()
def regret(
    i1: float = typer.Option(..., "--i1", help=I1_HELP + " The true human."),
    i2: float = typer.Option(..., "--i2", help=I2_HELP + " The true human."),
    ratio: float = typer.Option(3.0, "--ratio", help="t_r / t_h (the robot's g and c take 15*ratio s)."),
    human_pass_time: float = typer.Option(15.0, "--human-pass-time", help="Seconds of a human pass."),
    cubes: str = typer.Option("5,10,20,40", "--cubes", help="Puzzle sizes (game lengths), comma-separated."),
    planner: str = typer.Option("both", "--planner", help="optimal, C3 or both."),
    prior: str = typer.Option("1,1,1", "--prior", help="Dirichlet prior alpha_g,alpha_w,alpha_b."),
    games: int = typer.Option(2000, "--games", help="Paired games per puzzle size."),
    seed: int = typer.Option(1, "--seed", help="Seed."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """The adaptive robot's regret against the known-model robot for games of increasing length."""
    from hrcopt.tasks.assembly import HumanModel
    from hrcopt.humans.bayesian import DirichletHuman
    from hrcopt.tasks.assembly.compare import PLANNERS, regret_by_length
    from hrcopt.sim.engine import check_games
    from hrcopt.tasks.assembly import Durations

    check_games(games)
    model = HumanModel(i1, i2)
    durations = Durations.from_ratio(ratio).with_passes(human=human_pass_time)
    sizes = tuple(int(c) for c in numbers(cubes, "--cubes"))
    planners = PLANNERS if planner == "both" else (planner,)
    belief = DirichletHuman(numbers(prior, "--prior"))
    rows = [r.row() for p in planners for r in regret_by_length(durations, model, sizes, p, belief, games, seed)]
    if as_json:
        emit_json({"I1": model.i1, "I2": model.i2, "ratio": ratio, "human_pass_time": human_pass_time,
                   "prior": list(belief.alpha), "games": games, "seed": seed, "rows": rows})
        return
    typer.echo(f"I1={model.i1:g} I2={model.i2:g}, 1:{ratio:g}, {human_pass_time:g} s passes, prior {belief.alpha}, {games} games")
    typer.echo(f"{'planner':8s} {'cubes':>5s} {'known exact':>12s} {'adaptive':>10s} {'regret (s)':>14s} {'relative':>9s}")
    for r in rows:
        typer.echo(f"{r['planner']:8s} {r['cubes']:5d} {r['known_exact']:12.1f} {r['adaptive_mean']:10.1f} "
                   f"{r['regret']:7.1f} ± {r['regret_se']:4.1f} {r['relative_regret_pct']:8.2f}%")


def _objectives(weights: list[str] | None, scenario: object) -> list[dict[str, float] | None]:
    """Each ``--weights`` as metric -> eps (the scenario's own metrics named first)."""
    from hrcopt.metrics import parse_weights

    return [parse_weights(w, scenario) for w in weights] if weights else [None]


def _optimize_scenario(path: str, weights: list[str] | None, units: int | None, durations: str | None,
                       behaviour: str | None, iteration_time: float | None, start: str | None, as_json: bool) -> None:
    """``hrcopt optimize SCENARIO.toml``: the Bellman method's robot on the file's task, per objective."""
    from hrcopt.scenario import optimize_document

    s = scenario_for_run(path, units, durations, behaviour, iteration_time)
    first = json_object(start, "--start", '{"done": 1}')
    docs = [optimize_document(s, objective, start=first) for objective in _objectives(weights, s)]
    if as_json:
        emit_json([{"source": s.source, **d} for d in docs] if len(docs) > 1 else {"source": s.source, **docs[0]})
        return
    for doc in docs:
        typer.echo(f"{doc['scenario']} ({s.source}): {doc['units']} units{start_label(s, doc)}; "
                   f"objective {objective_label(doc['objective'])}")
        typer.echo("optimal policy (state at the iteration's start; actions observed -> robot):")
        by_state: dict[str, list[str]] = {}
        for row in doc["policy"]:
            seen = ", ".join(f"{k} {v}" for k, v in row["observed"].items()) or "first"
            by_state.setdefault(state_label(row["state"]), []).append(f"{seen} -> {row['action']}")
        for state, cells in by_state.items():
            typer.echo(f"  {state}: " + " / ".join(cells))
        echo_robots(s, doc, list(doc["expected_time"]))
        typer.echo(f"gap {s.metrics} -> optimal: {doc['gap_to_optimal_pct'][s.metrics]:.2f} %")
        echo_ties(doc["ties"])


def _compare_scenario(path: str, metrics: str | None, weights: list[str] | None, units: int | None,
                      durations: str | None, behaviour: str | None, iteration_time: float | None, as_json: bool,
                      policy: list[str] | None = None, start: str | None = None) -> None:
    """``hrcopt compare SCENARIO.toml``: the robots of the metric sets, the policies (and the optimum) exactly."""
    from hrcopt.scenario import compare_document

    s = scenario_for_run(path, units, durations, behaviour, iteration_time)
    names = metric_names(metrics)
    policies = read_policies(s, policy)
    first = json_object(start, "--start", '{"done": 1}')
    docs = [compare_document(s, names, objective, policies=policies, start=first) for objective in _objectives(weights, s)]
    if as_json:
        emit_json([{"source": s.source, **d} for d in docs] if len(docs) > 1 else {"source": s.source, **docs[0]})
        return
    for doc in docs:
        label = ",".join(f"{m}={e:g}" for m, e in doc["weights"].items()) if doc["weights"] else "as written"
        typer.echo(f"{doc['scenario']} ({s.source}): {doc['units']} units{start_label(s, doc)}; weights {label}; "
                   f"objective {objective_label(doc['objective'])}")
        echo_robots(s, doc, doc["robots"])
        for name, gap in doc.get("gap_to_optimal_pct", {}).items():
            if name != "optimal":
                typer.echo(f"  gap {name} -> optimal: {gap:.2f} %")
