"""``hrcopt gutter train``: the robot of the gutter-and-ball task (Sec. 3) learns by the Bellman
equation (Eq. 8), under one metric set and then the other; the command draws the learning
curve and the learned behaviour under both metric sets, and prints measured numbers."""

from pathlib import Path

import typer

from hrcopt.cli.app import PLAIN_HELP, app, emit_json, output_folder
from hrcopt.errors import InvalidGameError, UnknownNameError

gutter_app = typer.Typer(help="The gutter-and-ball task of Sec. 3 (reinforcement learning, dominance).",
                         no_args_is_help=True, rich_markup_mode=PLAIN_HELP)
app.add_typer(gutter_app, name="gutter")

EVALUATION_STARTS = (-0.4, -0.3, -0.2, -0.1, 0.1, 0.2, 0.3, 0.4)  # ball at rest, m from the centre
EVALUATION_REPEATS = 5
SHOWN_START = -0.4


def run_training(method: str, metrics: str, episodes: int, seed: int, out: Path | None) -> dict:
    """Train under every metric set, evaluate each on the same starts
    and human draws, draw the figures into ``out`` (none if None); return the measured document."""
    import numpy as np

    from hrcopt.report.gutter import behaviour_figure, learning_curve_figure
    from hrcopt.strategies import Dominance
    from hrcopt.tasks.gutter import METHODS, METRIC_SETS, GutterTask, evaluate, get_metric_set, simulate_episode, train

    if method not in METHODS:
        raise UnknownNameError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    chosen = get_metric_set(metrics)
    if episodes < 1:
        raise InvalidGameError(f"--episodes must be a positive integer, got {episodes}")
    if seed < 0:
        raise InvalidGameError(f"--seed must be an integer >= 0, got {seed}")
    task = GutterTask()
    order = list(METRIC_SETS)  # both metric sets, always in the same order (and colours)
    starts = np.tile(np.asarray(EVALUATION_STARTS) * task.physics.length, EVALUATION_REPEATS)
    summaries, shown, trainings = {}, {}, {}
    for name in order:
        training = train(task, name, method, episodes=episodes, rng=np.random.default_rng(seed))
        trainings[name] = training
        behaviour = evaluate(training.policy, starts, np.random.default_rng(seed + 1))
        summaries[name] = behaviour.summary()
        shown[name] = simulate_episode(task, get_metric_set(name), training.policy.chooser(Dominance()),
                                       SHOWN_START * task.physics.length, np.random.default_rng(seed + 2))
    curve = trainings[chosen.name].curve
    tag = f"{method}_{chosen.name.replace('+', '-')}"
    files = [] if out is None else [
        *learning_curve_figure(curve, out / f"gutter_learning_curve_{tag}",
                               title=f"Gutter task: {method} under metric set '{chosen.name}' (seed {seed})"),
        *behaviour_figure(shown, out / f"gutter_behaviour_{method}",
                          title=f"Learned behaviour ({method}): ball from {SHOWN_START:+g} m at rest, same human draws")]
    curve_doc = {"unit": curve.unit, "points": int(curve.returns.size),
                 "first_return": round(float(curve.returns[0]), 4) if np.isfinite(curve.returns[0]) else None,
                 "last_return": round(float(np.mean(curve.returns[-max(1, curve.returns.size // 20):])), 4)}
    shown_doc = {name: {"steps_to_centre": run.steps_to_centre,
                        "max_human_angle_deg": round(float(np.max(np.abs(run.human_posture))), 2)}
                 for name, run in shown.items()}
    return {"task": "gutter", "method": method, "metrics": chosen.name, "seed": seed,
            "episodes": episodes if method == "q-learning" else None,
            "evaluation": {"starts_m": list(EVALUATION_STARTS), "repeats": EVALUATION_REPEATS},
            "summary": summaries, "shown_episode": {"start_m": SHOWN_START, **shown_doc},
            "learning_curve": curve_doc, "files": [str(p) for p in files]}


@gutter_app.command("train")
def train_command(
    method: str = typer.Option("value-iteration", "--method", help="value-iteration (Eq. 8 on the discretized physics) or q-learning."),
    metrics: str = typer.Option("time", "--metrics", help="Metric set: time (time to completion) or time+posture."),
    episodes: int = typer.Option(5000, "--episodes", help="Q-learning training episodes (value iteration ignores it)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the human's draws and of Q-learning's exploration."),
    out: Path | None = typer.Option(None, "--out", help="Directory for the figures (PNG and SVG; default gutter_out; with "
                                                        "--json, none unless given). Figures of other methods in it are kept."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """Train the robot, draw the learning curve and the learned behaviour under both metric sets
    (time only vs time + posture), and print measured numbers."""
    if out is None and not as_json:
        out = Path("gutter_out")
    # each figure is named by its method: a folder collects both methods' figures (docs/gutter)
    doc = run_training(method, metrics, episodes, seed, None if out is None else output_folder(out, "--out", whole=False))
    if as_json:
        emit_json(doc)
        return
    typer.echo(f"gutter task, method {method}, learning curve under '{doc['metrics']}' "
               f"({doc['learning_curve']['unit']}s: return {doc['learning_curve']['first_return']} -> {doc['learning_curve']['last_return']})")
    typer.echo(f"evaluation: ball at rest at {len(EVALUATION_STARTS)} starts x {EVALUATION_REPEATS} human draws each")
    typer.echo(f"{'metric set':<14}{'final |C_b-C_g| m':>18}{'steps to centre':>17}{'completed':>11}{'out of comfort':>16}{'max human angle':>17}{'return':>9}")
    for name, s in doc["summary"].items():
        typer.echo(f"{name:<14}{s['final_distance_m']:>18.4f}{s['steps_to_centre']:>17.2f}{s['completed']:>11.2%}"
                   f"{s['out_of_comfort']:>16.2%}{s['max_human_angle_deg']:>16.1f}°{s['mean_return']:>9.3f}")
    for name, s in doc["summary"].items():
        steps = ", ".join(f"{a} x{n}" for a, n in s["robot_angle_steps"].items() if n)
        typer.echo(f"{name}: robot angles {steps} (of {sum(s['robot_angle_steps'].values())} steps); angle the human "
                   f"holds: median {s['median_human_angle_deg']:.1f}°, 90th percentile {s['p90_human_angle_deg']:.1f}°")
    for path in doc["files"]:
        typer.echo(f"wrote {path}")
