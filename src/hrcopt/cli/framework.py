"""``hrcopt decide``, ``hrcopt tree`` and ``hrcopt replay``: the decision framework applied to
the assembly task (Sec. 5.1-5.3, Figure 4, Table 3); ``hrcopt decide --scenario`` also decides
in a state of a scenario file's task (the document of ``POST /v1/decide``), and ``hrcopt
tree`` draws a scenario file's trees (one iteration, or the whole task over D iterations)."""

import typer

from hrcopt.cli.app import BEHAVIOUR_HELP, DURATIONS_HELP, I1_HELP, I2_HELP, ITERATION_TIME_HELP, UNITS_HELP, app, emit_json, json_object
from hrcopt.cli.scenario import tie_text

CASE_HELP = ("The metric set: C1 (state of the art, the default), C2 (Eq. 13, time), C3 (Eq. 14, needs --i1 --i2) or any "
             "registered one (hrcopt metrics).")
HUMAN_TIME_HELP = "Human durations: one number (g and b; a wait takes 0 s) or three, g,w,b."
ROBOT_TIME_HELP = "Robot durations: one number (g and c; a wait takes 0 s) or three, g,w,c."


def _robot(case: str | None, human_time: str, robot_time: str, i1: float | None, i2: float | None):
    from hrcopt.metrics import get_metric_set
    from hrcopt.tasks.assembly import REFERENCE_SET, Durations, HumanModel, robot

    metrics = get_metric_set(REFERENCE_SET if case is None else case)
    durations = Durations(human_time.split(",") if isinstance(human_time, str) else human_time,
                          robot_time.split(",") if isinstance(robot_time, str) else robot_time)
    model = None
    if metrics.quantities or i1 is not None or i2 is not None:
        if i1 is None or i2 is None:
            from hrcopt.errors import InvalidProbabilityError

            names = ", ".join(q.name for q in metrics.quantities)
            raise InvalidProbabilityError(f"metric set {metrics.name} reads {names} (Eq. 15), computed from the human model: "
                                          "give both --i1 and --i2 (probabilities in [0, 1])" if names else
                                          "the human model needs both --i1 and --i2 (probabilities in [0, 1])")
        model = HumanModel(i1, i2)
    return robot(metrics, durations, model)


@app.command()
def decide(
    ctx: typer.Context,
    human_action: str | None = typer.Option(None, "--human-action", help="The puzzle: the human's action, g, w or b."),
    case: str | None = typer.Option(None, "--case", help=CASE_HELP + " For --scenario: default, the file's own."),
    human_time: str = typer.Option("20", "--human-time", help=HUMAN_TIME_HELP),
    robot_time: str = typer.Option("60", "--robot-time", help=ROBOT_TIME_HELP),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " For C3."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " For C3."),
    scenario: str | None = typer.Option(None, "--scenario", help="A scenario file with a [task] table, or the name of a "
                                        "shipped one: the robot's decision in its task, as POST /v1/decide answers it."),
    state: str | None = typer.Option(None, "--state", help='With --scenario: the task\'s state as JSON, e.g. {"done": 1, '
                                     '"tool_ready": true} (a key left out takes its initial value; default: the initial state).'),
    given: str | None = typer.Option(None, "--given", help='With --scenario: the actions played so far in the iteration, '
                                     'by agent, as JSON, e.g. {"worker": "fasten"} (default: none).'),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """The robot's decision (Eq. 6) after one human action, with the utility of each robot action;
    with --scenario, in a state of a scenario file's task."""
    from hrcopt.cli.scenario import refuse_options

    if scenario is not None:
        refuse_options(ctx, ("human_action", "human_time", "robot_time", "i1", "i2"),
                       "no puzzle option with --scenario (a scenario file's task takes --given and --state)")
        _scenario_decision(scenario, case, given, state, as_json)
        return
    refuse_options(ctx, ("state", "given"), "--scenario FILE for this option (the puzzle's decision takes --human-action)")
    if human_action is None:
        from hrcopt.errors import UnknownActionError

        raise UnknownActionError("--human-action: expected the human's action, g, w or b (or --scenario FILE for a "
                                 "scenario file's task)")
    agent = _robot(case, human_time, robot_time, i1, i2)
    d = agent.decide(human_action)
    doc = {"case": d.case, "human_action": d.human_action, "robot_action": d.robot_action,
           "utilities": {k: round(v, 6) for k, v in d.utilities.items()}}
    if d.t_c1 is not None:
        doc["t_C1"], doc["t_C2"] = d.t_c1, d.t_c2
    doc["tie"] = d.tie
    if as_json:
        emit_json(doc)
        return
    typer.echo(f"case {d.case}: human {d.human_action} -> robot {d.robot_action}")
    for action, u in d.utilities.items():
        mark = "*" if action == d.robot_action else " "
        typer.echo(f" {mark} U(robot {action}) = {u:.4f}")
    if d.t_c1 is not None:
        typer.echo(f"   t_C1 = {d.t_c1:.4f} s, t_C2 = {d.t_c2:.4f} s (Eq. 15)")
    if d.tie is not None:
        typer.echo(f"  {tie_text(d.tie, d.robot_action)}")


def _scenario_decision(path: str, case: str | None, given: str | None, state: str | None, as_json: bool) -> None:
    """``hrcopt decide --scenario``: the document of POST /v1/decide for the file's task."""
    from hrcopt.cli.scenario import scenario_for_run
    from hrcopt.errors import ScenarioError
    from hrcopt.metrics import get_metric_set
    from hrcopt.tasks.decisions import decision_document

    s = scenario_for_run(path)
    task = s.task
    actions = json_object(given, "--given", '{"worker": "fasten"}') or {}
    bad = next((f"{k}: {v!r}" for k, v in actions.items() if not isinstance(v, str)), None)
    if bad is not None:
        raise ScenarioError(f'--given: expected an action name for each agent, e.g. {{"worker": "fasten"}}, got {bad}')
    doc = decision_document(s.name, task, get_metric_set(case or s.metrics, task), actions,
                            state=json_object(state, "--state", '{"done": 1}'))
    if as_json:
        emit_json(doc)
        return
    seen = ", ".join(f"{k} {v}" for k, v in actions.items()) or "no action yet"
    typer.echo(f"{doc['task']}, metrics {doc['metrics']}, {'the initial state' if state is None else 'state ' + state}: "
               f"after {seen} -> {doc['agent']} {doc['action']}")
    for action, u in doc["utilities"].items():
        mark = "*" if action == doc["action"] else " "
        typer.echo(f" {mark} U({doc['agent']} {action}) = {u:.4f}")
    if doc["tie"] is not None:
        typer.echo(f"  {tie_text(doc['tie'], doc['action'])}")


@app.command()
def tree(
    ctx: typer.Context,
    scenario: str | None = typer.Argument(None, help="A scenario file (TOML) or the name of a shipped one; without it, "
                                          "the paper's puzzle."),
    case: str | None = typer.Option(None, "--case", help=CASE_HELP + " For a scenario file: default, the file's own."),
    human_time: str = typer.Option("20", "--human-time", help=HUMAN_TIME_HELP),
    robot_time: str = typer.Option("60", "--robot-time", help=ROBOT_TIME_HELP),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " For C3 and --iterations."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " For C3 and --iterations."),
    fmt: str = typer.Option("text", "--format", help="text, dot or json (dot: one iteration only)."),
    iterations: int | None = typer.Option(
        None, "--iterations", help="Unroll the whole task over D iterations (the human a chance node, the robot "
        "choosing to minimise --weights), solved by backward induction; without it, the iteration's PIEF tree."),
    cubes: int = typer.Option(4, "--cubes", help="Cubes of the puzzle (with --iterations)."),
    correction: str = typer.Option("immediate", "--correction", help="immediate or deferred (with --iterations)."),
    weights: str | None = typer.Option(None, "--weights", help="What the robot minimises with --iterations, "
                                       "metric=eps,... (default time=1)."),
    horizon: str = typer.Option("optimal", "--horizon", help="Worth of a leaf after D iterations: optimal (the "
                                "optimal expected cost to complete) or zero."),
    units: int | None = typer.Option(None, "--units", help=UNITS_HELP),
    durations: str | None = typer.Option(None, "--durations", help=DURATIONS_HELP),
    behaviour: str | None = typer.Option(None, "--behaviour", help=BEHAVIOUR_HELP),
    iteration_time: float | None = typer.Option(None, "--iteration-time", help=ITERATION_TIME_HELP),
) -> None:
    """Draw the iteration's PIEF tree (Figure 4): utilities at the leaves, equilibrium marked; or,
    with --iterations D, the whole task's tree over D iterations."""
    from hrcopt.errors import UnknownNameError

    from hrcopt.cli.scenario import given_options, refuse_options

    if fmt not in ("text", "dot", "json"):
        raise UnknownNameError(f"unknown format {fmt!r}; expected text, dot or json")
    if scenario is not None:
        refuse_options(ctx, ("human_time", "robot_time", "i1", "i2", "cubes", "correction"),
                       "an option of a scenario file (--units, --durations, --behaviour): the puzzle's options do not "
                       "apply to a scenario file")
        _scenario_tree(scenario, None if "--case" not in given_options(ctx, ("case",)) else case, fmt, iterations,
                       weights, horizon, units, durations, behaviour, iteration_time)
        return
    refuse_options(ctx, ("units", "durations", "behaviour", "iteration_time"), "a scenario file (hrcopt tree SCENARIO.toml ...) for this option")
    if iterations is not None:
        _task_tree(iterations, human_time, robot_time, i1, i2, fmt, cubes, correction, weights, horizon)
        return
    from hrcopt.report.tree import tree_dot, tree_json, tree_text

    agent = _robot(case, human_time, robot_time, i1, i2)
    solution = agent.decision.strategy.solve(agent.game)
    if fmt == "json":
        emit_json({"case": agent.case.name, **tree_json(agent.game, solution.plan)})
    elif fmt == "dot":
        typer.echo(tree_dot(agent.game, solution.plan))
    else:
        typer.echo(f"case {agent.case.name}, t = {agent.task.iteration_time:g} s")
        typer.echo(tree_text(agent.game, solution.plan))


def _task_tree(iterations: int, human_time: str, robot_time: str, i1: float | None, i2: float | None, fmt: str,
               cubes: int, correction: str, weights: str | None, horizon: str) -> None:
    from hrcopt.errors import InvalidGameError, InvalidProbabilityError
    from hrcopt.tasks.assembly import HumanModel
    from hrcopt.metrics import parse_weights
    from hrcopt.sim.optimal import whole_task_tree
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    if fmt == "dot":
        raise InvalidGameError("--format dot draws one iteration's tree; a whole-task tree is printed as text or json")
    if i1 is None or i2 is None:
        raise InvalidProbabilityError("a whole-task tree draws the human's actions: give --i1 and --i2 (the human model)")
    durations = Durations(human_time.split(","), robot_time.split(","))
    model = HumanModel(i1, i2)
    task = AssemblyTask(durations, cubes, correction)
    result = whole_task_tree(task, iterations, parse_weights(weights) if weights else None, {"human": model}, horizon)
    _print_task_tree(result, iterations, horizon, fmt, f"{cubes} cubes ({correction} corrections)", f"human I1={i1:g} I2={i2:g}",
                     {"cubes": cubes, "correction": correction, "i1": i1, "i2": i2, "human_time": list(durations.human),
                      "robot_time": list(durations.robot)})


def _print_task_tree(result, iterations: int, horizon: str, fmt: str, what: str, humans: str,  # noqa: ANN001
                     labels: dict) -> None:
    """The whole-task tree's summary: its size, the value from the start (beside the Bellman
    method's over the whole task) and the robot's choices in the first iteration."""
    counts = result.tree.counts
    names = [a.name for a in result.tree.table.task.agents]
    choices = {", ".join(f"{n} {a}" for n, a in zip(names, k)): v for k, v in result.first_choices().items()}
    ties = {", ".join(f"{n} {a}" for n, a in zip(names, k)): v for k, v in result.first_ties().items()}
    objective = ",".join(f"{m}={e:g}" for m, e in result.weights.items())
    if fmt == "json":
        emit_json({"iterations": iterations, **labels, "objective": result.weights,
                   "horizon": horizon, "nodes": counts, "value": result.value,
                   "optimal_value": result.plan.expected_cost if result.plan is not None else None,
                   "first_iteration": choices, "first_iteration_ties": ties})
        return
    worth = ("the optimal expected cost to complete" if horizon == "optimal" else "0")
    typer.echo(f"whole-task tree: {what}, {iterations} iterations, {humans}, the robot minimising {objective}")
    typer.echo(f"nodes: {counts['nodes']:,} (human chance {counts['chance']:,}, robot {counts['decision']:,}, leaves "
               f"{counts['leaves']:,}: {counts['complete']:,} task complete, {counts['horizon']:,} at the horizon, worth {worth})")
    line = f"expected cost from the start: {result.value:.4f}"
    if result.plan is not None:
        line += f" (the Bellman method's over the whole task: {result.plan.expected_cost:.4f})"
    typer.echo(line)
    typer.echo("robot's choices in the first iteration: " + "; ".join(f"{k} -> {v}" for k, v in choices.items()))
    for seen, tied in ties.items():
        typer.echo(f"  tie after {seen}: " + " or ".join(tied) + f" (expected cost {min(tied.values()):.4f} each); "
                   f"the tree took {choices[seen]}")


def _scenario_tree(path: str, case: str | None, fmt: str, iterations: int | None, weights: str | None, horizon: str,
                   units: int | None, durations: str | None, behaviour: str | None, iteration_time: float | None) -> None:
    """``hrcopt tree SCENARIO``: the PIEF tree of the task's first iteration under the file's
    metric set (or ``--case``) with its decision function d_{M,S}, or the whole-task tree."""
    from hrcopt.cli.scenario import scenario_for_run, with_run_parameters
    from hrcopt.errors import InvalidGameError
    from hrcopt.scenario import load_scenario
    from hrcopt.scenario.documents import decision_ties

    if iterations is None:
        from hrcopt.report.tree import tree_dot, tree_json, tree_text

        s = with_run_parameters(load_scenario(path), units, durations, behaviour, iteration_time)
        robot = s.robot(case)
        iteration = robot.iteration(s.initial_state())
        d = s.decision_function()
        game = d.game(iteration, robot.metrics)
        plan = d.strategy.solve(game).plan
        if fmt == "json":
            emit_json({"scenario": s.name, "metrics": robot.metrics.name, **tree_json(game, plan)})
        elif fmt == "dot":
            typer.echo(tree_dot(game, plan))
        else:
            typer.echo(f"scenario {s.name}, metrics {robot.metrics.name}, t = {iteration.iteration_time:g} s")
            typer.echo(tree_text(game, plan))
            for given, tie in decision_ties(s, robot):
                seen = ", ".join(f"{k} {v}" for k, v in given.items())
                chosen = robot.decision_after(s.initial_state(), given).action
                typer.echo(f"after {seen}: {tie_text(tie, chosen)}")
        return
    from hrcopt.metrics import parse_weights
    from hrcopt.sim.optimal import whole_task_tree

    if fmt == "dot":
        raise InvalidGameError("--format dot draws one iteration's tree; a whole-task tree is printed as text or json")
    if case is not None:
        raise InvalidGameError("--case: a whole-task tree minimises --weights (default time=1), not a metric set's utilities")
    s = scenario_for_run(path, units, durations, behaviour, iteration_time)
    result = whole_task_tree(s.task, iterations, parse_weights(weights, s) if weights else None, s.humans(), horizon)
    models = ", ".join(f"{name} " + " ".join(f"P({a})={p:g}" for a, p in getattr(model, "probabilities", {}).items())
                       for name, model in s.humans().items())
    _print_task_tree(result, iterations, horizon, fmt, f"scenario {s.name} ({s.task.spec.units} units)", models,
                     {"scenario": s.name})


@app.command("replay")
def replay_command(
    human_actions: str = typer.Option(..., "--human-actions", help="Comma-separated human actions, e.g. b,g,g."),
    case: str | None = typer.Option(None, "--case", help=CASE_HELP),
    human_time: str = typer.Option("20", "--human-time", help=HUMAN_TIME_HELP),
    robot_time: str = typer.Option("60", "--robot-time", help=ROBOT_TIME_HELP),
    cubes: int | None = typer.Option(None, "--cubes", help="Puzzle size; default: the sequence is a whole session."),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " For C3."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " For C3."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """Play a given human sequence against the robot and print Table 3's rows."""
    from hrcopt.tasks.assembly import replay

    agent = _robot(case, human_time, robot_time, i1, i2)
    rows = replay(agent, [a.strip() for a in human_actions.split(",") if a.strip()], cubes)
    total = sum(r.time for r in rows)
    if as_json:
        emit_json({"case": agent.case.name, "iterations": [{"human": r.human, "robot": r.robot, "time": r.time} for r in rows],
                   "total_time": total})
        return
    typer.echo(f"case {agent.case.name}")
    typer.echo(f"{'iteration':>9}  {'human':>5}  {'robot':>5}  {'time (s)':>8}")
    for k, r in enumerate(rows, 1):
        typer.echo(f"{k:>9}  {r.human:>5}  {r.robot or '-':>5}  {r.time:>8g}")
    typer.echo(f"total time: {total:g} s")
