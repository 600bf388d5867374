"""``hrcopt study fit``, ``hrcopt study predict``, ``hrcopt study simulate`` and ``hrcopt bayes``:
the human model measured from a study (Sec. 5.3's records, Sec. 5.4.1's model), what it
predicts, simulated studies, and the Bayes-adaptive robot. Thin shells over
:mod:`hrcopt.study.fit`, :mod:`hrcopt.study.predict`, :mod:`hrcopt.study.simulate` and
:mod:`hrcopt.sim.bayes_adaptive`."""

from pathlib import Path

import typer

from hrcopt.cli.app import (PROTOCOL_HELP, app, assembly_model, emit_json, existing_db, human_model_file, info, numbers, output_file,
                            output_folder, stages, study_case, study_protocol)
from hrcopt.cli.study import SCENARIO_HELP, scenario_tasks, study_app
from hrcopt.errors import HrcoptError

@study_app.command("fit")
def fit(
    db: Path | None = typer.Option(None, "--db", help="The study's SQLite file (web and robot-loop sessions alike)."),
    csv: Path | None = typer.Option(None, "--csv", help="Or a CSV of turns (columns participant, action, ...; any task)."),
    actions: str | None = typer.Option(None, "--actions", help="The human's actions in the task's order (CSV; default g,w,b)."),
    out: Path | None = typer.Option(None, "--out", help="Directory to write the model and the report into (default fit; "
                                                        "with --json, none unless given)."),
    kinds: str = typer.Option("training,study", "--kinds", help="Session kinds fitted (database)."),
    task: str | None = typer.Option(None, "--task", help="The task whose sessions are fitted (database; default: the only "
                                                         "one played, the puzzle's are 'assembly')."),
    level: float = typer.Option(0.9, "--level", help="Credible level of the intervals."),
    seed: int = typer.Option(1, "--seed", help="Seed of every random draw of the fit."),
    bootstrap: int = typer.Option(200, "--bootstrap", help="Parametric-bootstrap replications of the duration checks."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw the figures (PNG and SVG)."),
    as_json: bool = typer.Option(False, "--json", help="Print the fit (without the posterior draws) as one JSON document."),
) -> None:
    """Fit the human model (action probabilities per participant and for the population,
    durations, learning, checks) and write DIR/model.json, the file that --model options read."""
    from hrcopt.report.fit import write_fit_report
    from hrcopt.study import StudyStore
    from hrcopt.study.fit import fit_stages, fit_study, turns_from_csv, turns_from_store

    if (db is None) == (csv is None):
        raise HrcoptError("give one of --db FILE (a study database) or --csv FILE (a CSV of turns)")
    if out is None and not as_json:
        out = Path("fit")
    if out is not None:
        output_folder(out, "--out")
    if db is not None:
        data = turns_from_store(StudyStore(existing_db(db), read_only=True), tuple(k.strip() for k in kinds.split(",") if k.strip()),
                                task)
    else:
        data = turns_from_csv(csv, None if actions is None else tuple(a.strip() for a in actions.split(",") if a.strip()))  # type: ignore[arg-type]
    report = () if out is None else ("report",)
    with stages((*fit_stages(data.actions), *report), "fitting", as_json) as done:
        result = fit_study(data, level, seed, bootstrap, advance=done)
        paths = [] if out is None else write_fit_report(result, out, figures)
        if report:
            done("report")
    for warning in result.warnings:
        typer.echo(f"hrcopt: warning: {warning}", err=True)
    if as_json:
        emit_json({**result.summary(), "files": [str(p) for p in paths]})
        return
    src = result.source
    typer.echo(f"{src['participants']} participants, {src['sessions']} sessions, {src['turns']} turns "
               f"({src['turns_counted']} counted)")
    c = result.concentration()
    for r in result.population_rows():
        typer.echo(f"P({r['action']}) = {r['mean']:.3f}  ({100 * level:g} %: {r['mean_lower']:.3f} - {r['mean_upper']:.3f}; "
                   f"a new participant {r['new_participant_lower']:.3f} - {r['new_participant_upper']:.3f})")
    typer.echo(f"concentration {c['median']:.2f} ({c['lower']:.2f} - {c['upper']:.2f})")
    for a, d in result.durations.items():
        check = "not checked" if d.bootstrap == 0 else f"KS p = {d.ks_pvalue:.3f}"
        typer.echo(f"duration of {a}: median {d.median_s:.2f} s, sigma {d.sigma:.3f} ({check})")
    for t in result.learning:
        typer.echo(f"learning: P({t.action}) against the {t.against}: slope {t.slope:+.4f} per step, {t.verdict}")
    typer.echo(f"model: {paths[0]}")  # model.json, written first


@study_app.command("predict")
def predict(
    model: Path = typer.Option(..., "--model", help="The fitted model (model.json of 'hrcopt study fit') or a population TOML."),
    metrics: str | None = typer.Option(None, "--metrics",
                                       help="Robots (CSV): metric sets (C1, C2, C3, ...), optimal, oracle (knows each participant), "
                                            "adaptive (posterior mean), bayes (Bayes-adaptive); default: the paper's C1, C2, C3 "
                                            "and optimal."),
    draws: int = typer.Option(200, "--draws", help="Draws of the population from its posterior."),
    per_draw: int = typer.Option(10, "--per-draw", help="Participants drawn per population draw."),
    seed: int = typer.Option(1, "--seed", help="Seed of the draws."),
    level: float = typer.Option(0.9, "--level", help="Level of the intervals."),
    horizon: int = typer.Option(40, "--horizon", help="Human actions the learning robots plan on (adaptive, bayes)."),
    out: Path | None = typer.Option(None, "--out", help="Directory to write predict.json, predict.csv and predict.md into."),
    scenario: list[str] | None = typer.Option(None, "--scenario", help=SCENARIO_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """Expected task time and human errors of each robot on the study's puzzles (or the task its
    sessions played), with intervals carrying the population's uncertainty (each draw evaluated
    exactly)."""
    from hrcopt.report.fit import predict_markdown, write_json
    from hrcopt.report.study import _write_csv
    from hrcopt.study.predict import predict as run

    if out is not None:
        output_folder(out, "--out")
    scenario_tasks(scenario)
    robots = {} if metrics is None else {"robots": tuple(metrics.split(","))}
    prediction = run(human_model_file(model), draws=draws, per_draw=per_draw, seed=seed, level=level, horizon=horizon, **robots)
    doc = prediction.document()
    if out is not None:
        from hrcopt.files import atomic_write, whole_folder

        rows = prediction.rows()
        text = predict_markdown(prediction)
        with whole_folder(out) as new:
            written = [write_json(new.path / "predict.json", doc), _write_csv(new.path / "predict.csv", rows, list(rows[0].keys())),
                       atomic_write(new.path / "predict.md", lambda p: p.write_text(text, encoding="utf-8"))]
        doc["files"] = [str(f) for f in new.final(written)]
    if as_json:
        emit_json(doc)
        return
    typer.echo(f"{draws} x {per_draw} participants drawn from {model}; {100 * level:g} % intervals")
    typer.echo(f"{'puzzle':<10} {'robot':<9} {'time (s)':>9}  {'population mean':>17}  {'participants':>15}  {'errors':>6}")
    for r in prediction.rows():
        typer.echo(f"{r['puzzle']:<10} {r['robot']:<9} {r['time_s']:9.1f}  {r['time_s_population_low']:7.1f} - "
                   f"{r['time_s_population_high']:7.1f}  {r['time_s_participant_low']:6.1f} - {r['time_s_participant_high']:6.1f}  "
                   f"{r['human_errors']:6.2f}")
    for f in doc.get("files", []):
        typer.echo(f)


@study_app.command("simulate")
def simulate(
    population: Path = typer.Option(..., "--population", help="The population: a fitted model.json or a population TOML."),
    participants: int = typer.Option(20, "--participants", help="Simulated participants."),
    db: Path = typer.Option(..., "--db", help="The study's SQLite file (created if missing; participants are added)."),
    seed: int = typer.Option(1, "--seed", help="Seed of every draw."),
    case: str | None = typer.Option(None, "--case", help="The robot's case: C1, C2 (the paper's study, the default) or C3 "
                                    "(on the population mean)."),
    turn_limit: float = typer.Option(20.0, "--turn-limit", help="Seconds per human turn; a turn not played in time is a pass."),
    truth: Path | None = typer.Option(None, "--truth", help="Write each participant's drawn probabilities here (JSON)."),
    scenario: list[str] | None = typer.Option(None, "--scenario", help=SCENARIO_HELP),
    sessions: int | None = typer.Option(None, "--sessions", help="A task's population: sessions of the task per participant "
                                                                "(default 3)."),
    protocol: str | None = typer.Option(None, "--protocol", help=PROTOCOL_HELP + " Its puzzles under its conditions (with "
                                        "--case: under that one). Default: Sec. 5.3.1's puzzles under --case."),
) -> None:
    """Fill a study database with participants drawn from a population, through the same session
    code as the web page (simulated clock): the puzzles of Sec. 5.3.1 (or of a protocol file), or
    the task the population was fitted on."""
    from hrcopt.report.fit import write_json
    from hrcopt.study import StudyStore
    from hrcopt.study.simulate import simulate_study

    output_file(db, "--db")
    if truth is not None:
        output_file(truth, "--truth")
    scenario_tasks(scenario)
    pop = human_model_file(population)
    plan = None if protocol is None else study_protocol(protocol, case)  # a bad file is said before the study is opened
    store = StudyStore(db)
    try:
        if plan is None:
            people = simulate_study(store, pop, participants, seed, study_case(case), turn_limit, sessions=sessions)
        else:
            people = simulate_study(store, pop, participants, seed, None, turn_limit, sessions=sessions, protocol=plan)
    finally:
        store.close()
    if truth is not None:
        write_json(truth, {"population": str(population), "seed": seed,
                           "participants": [{"id": p.id, "probabilities": p.probabilities, "sessions": list(p.sessions)} for p in people]})
    turns = sum(len(p.sessions) for p in people)
    typer.echo(f"{len(people)} simulated participants ({turns} sessions) added to {db}")


@app.command()
def bayes(
    model: Path | None = typer.Option(None, "--model", help="The population: a fitted model.json or a population TOML."),
    prior: str | None = typer.Option(None, "--prior", help="Or its Dirichlet alpha_g,alpha_w,alpha_b."),
    grid: bool = typer.Option(False, "--grid", help="Over the paper's 65 human models instead: populations "
                                                   "Dirichlet(1 + concentration * (I1, I2, I3))."),
    concentration: float = typer.Option(10.0, "--concentration", help="With --grid: the pseudo-actions around each grid point."),
    cubes: str = typer.Option("5", "--cubes", help="Puzzle sizes, comma-separated."),
    ratios: str = typer.Option("3", "--ratios", help="t_r / t_h ratios (the robot's g and c take 15*ratio s), comma-separated."),
    pass_times: str = typer.Option("0", "--pass-times", help="Human pass durations (s), comma-separated."),
    human_time: float = typer.Option(15.0, "--human-time", help="Seconds of the human's g and b (15 in Sec. 5.4, 20 in Sec. 5.3)."),
    robot_pass_time: float = typer.Option(0.0, "--robot-pass-time", help="Seconds of a robot pass (0 in Sec. 5.4; Nao: 20)."),
    horizon: int = typer.Option(60, "--horizon", help="Human actions the robots learn from (the belief layers)."),
    last_slot_errors: bool = typer.Option(False, "--last-slot-errors", help="The paper's simulation model (Sec. 5.4: the "
                                          "human may err on every turn) instead of the real puzzle's rules (no error on the "
                                          "last empty slot)."),
    humans: int = typer.Option(200, "--humans", help="Humans drawn from the population for the per-human comparison."),
    workers: int | None = typer.Option(None, "--workers", help="With --grid: solve the configurations on a local Dask cluster "
                                       "of N worker processes."),
    cluster: str | None = typer.Option(None, "--cluster", help="With --grid: solve the configurations on an existing Dask "
                                       "scheduler (tcp://host:port)."),
    seed: int = typer.Option(1, "--seed", help="Seed of the drawn humans."),
    out: Path | None = typer.Option(None, "--out", help="Directory to write bayes.json and bayes.csv into."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """The Bayes-adaptive robot against the posterior-mean robot (true values on the population
    they are built for, bracketed), the task's robots that plan on the human and the optimum, for one population (DIR/bayes.csv) or over the paper's grid
    (DIR/bayes_grid.csv)."""
    import numpy as np

    from hrcopt.tasks.assembly.bayes_grid import gain_grid, population_comparison

    if sum(x is not None for x in (model, prior)) + grid != 1:
        raise HrcoptError("give one of --model FILE, --prior a,b,c or --grid")
    if out is not None:  # one pair of files for a population, another for the grid: a folder may hold both
        output_folder(out, "--out", whole=False)
    sizes = tuple(int(c) for c in numbers(cubes, "--cubes"))
    ks = numbers(ratios, "--ratios")
    times = numbers(pass_times, "--pass-times")
    if grid:
        rows = gain_grid(sizes, ks, times, concentration, horizon, log=info, human_time=human_time, robot_pass_time=robot_pass_time,
                         last_slot_errors=last_slot_errors, workers=workers, cluster=cluster)
        doc = {"concentration": concentration, "horizon": horizon, "last_slot_errors": last_slot_errors, "rows": rows}
    else:
        if model is not None:
            assembly_model(model)
            alpha = tuple(float(a) for a in human_model_file(model).alpha)
        else:
            alpha = numbers(prior, "--prior")  # type: ignore[arg-type]
        rows = population_comparison(alpha, sizes, ks, times, horizon, humans, np.random.default_rng(seed), log=info,
                                     human_time=human_time, robot_pass_time=robot_pass_time, last_slot_errors=last_slot_errors)
        doc = {"alpha": list(alpha), "horizon": horizon, "last_slot_errors": last_slot_errors, "humans": humans, "seed": seed,
               "rows": rows}
    if out is not None:  # the report modules (matplotlib, scipy.stats) only when files are written
        from hrcopt.report.fit import write_json
        from hrcopt.report.study import _write_csv

        stem = "bayes_grid" if grid else "bayes"
        doc["files"] = [str(write_json(out / f"{stem}.json", doc)), str(_write_csv(out / f"{stem}.csv", rows, list(rows[0].keys())))]
    if as_json:
        emit_json(doc)
        return
    if grid:
        typer.echo(f"{'cubes':>5} {'ratio':>5} {'pass':>4} {'I1':>4} {'I2':>4} {'bayes (s)':>10} {'post. mean (s)':>14} {'gain':>8}  established")
        for r in rows:
            typer.echo(f"{r['cubes']:5d} {r['ratio']:5g} {r['human_pass_time']:4g} {r['I1']:4g} {r['I2']:4g} {r['bayes']:10.2f} "
                       f"{r['posterior_mean']:14.2f} {r['gain_pct']:7.3f}%  {'yes' if r['gain_established'] else 'no'}")
        return
    last = None
    for r in rows:
        config = (r["cubes"], r["ratio"], r["human_pass_time"])
        if config != last:
            typer.echo(f"{r['cubes']} cubes, 1:{r['ratio']:g}, {r['human_pass_time']:g} s human passes ({r['humans']} humans drawn)")
            typer.echo(f"  {'robot':<27} {'expected time (s)':>24} {'regret (s)':>22}   population (true value, bracket)")
            last = config
        exact = "" if r["population_value"] is None else \
            f"   {r['population_value']:.2f} [{r['population_low']:.2f}, {r['population_high']:.2f}]"
        typer.echo(f"  {r['robot']:<27} {r['mean']:8.1f} ({r['mean_low']:6.1f} - {r['mean_high']:6.1f})"
                   f" {r['regret']:7.2f} ({r['regret_low']:5.2f} - {r['regret_high']:5.2f}){exact}")
