"""``hrcopt run``, ``hrcopt scenarios``, ``hrcopt metrics`` and ``hrcopt export-efg``: tasks
written as scenario files (TOML), the metric catalogue of Table S1 and the export of an
iteration's tree to Gambit. Thin shells over :mod:`hrcopt.scenario`, :mod:`hrcopt.metrics` and
:mod:`hrcopt.interop.gambit`.

Also what ``hrcopt simulate``, ``optimize`` and ``compare`` share when they are given a scenario
file: its per-run parameters (``--units``, ``--durations``, ``--behaviour``,
``--iteration-time``), the refusal of the puzzle's own options, and the text they print."""

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from hrcopt.cli.app import BEHAVIOUR_HELP, DURATIONS_HELP, ITERATION_TIME_HELP, UNITS_HELP, app, emit_json, output_file
from hrcopt.errors import ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from hrcopt.scenario import Scenario

SCENARIO_HELP = "A scenario file (TOML), or the name of a shipped one (see `hrcopt scenarios`)."
TASK_SCENARIO_HELP = ("A scenario file (TOML) with a [task] table, or the name of a shipped one (see `hrcopt scenarios`); "
                      "without it, the paper's puzzle.")
METRICS_HELP = "Scenario file: the metric sets' robots, comma-separated names (the file's or registered ones)."


# -- scenario files given to simulate / optimize / compare --------------------------------------
def _source_name(ctx: typer.Context, name: str) -> str:
    getter = getattr(ctx, "get_parameter_source", None)
    source = getter(name) if callable(getter) else None
    return "DEFAULT" if source is None else getattr(source, "name", str(source))


def given_options(ctx: typer.Context, names: Iterable[str]) -> list[str]:
    """The options among ``names`` (parameter names) given on the command line."""
    flags = {p.name: (p.opts[0] if getattr(p, "opts", None) else p.name) for p in ctx.command.params}
    return [flags.get(n, n) for n in names if _source_name(ctx, n) not in ("DEFAULT", "DEFAULT_MAP")]


def refuse_options(ctx: typer.Context, names: Iterable[str], why: str) -> None:
    """One clear error when an option of ``names`` was given where it does not apply."""
    given = given_options(ctx, names)
    if given:
        raise ScenarioError(f"{given[0]}: expected {why}")


def _assignments(text: str, option: str) -> dict[str, dict[str, float]]:
    """``agent.action=value,...`` -> {agent: {action: value}}."""
    out: dict[str, dict[str, float]] = {}
    items = [p.strip() for p in text.split(",") if p.strip()]
    if not items:
        raise ScenarioError(f"{option}: expected agent.action=value,..., got {text!r}")
    for item in items:
        key, sep, value = item.partition("=")
        agent, dot, action = key.strip().partition(".")
        if not sep or not dot or not agent or not action:
            raise ScenarioError(f"{option}: expected agent.action=value (e.g. robot.g=45), got {item!r}")
        try:
            number = float(value)
        except ValueError:
            raise ScenarioError(f"{option}: expected a number for {key.strip()}, got {value.strip()!r}") from None
        if not math.isfinite(number):
            raise ScenarioError(f"{option}: expected a finite number for {key.strip()}, got {value.strip()!r}")
        if action in out.get(agent, {}):
            raise ScenarioError(f"{option}: expected each agent.action once, got {key.strip()} twice")
        out.setdefault(agent, {})[action] = number
    return out


def scenario_for_run(path: str, units: int | None = None, durations: str | None = None, behaviour: str | None = None,
                     iteration_time: float | None = None) -> "Scenario":
    """The scenario file with the run's parameters (validated as the file is)."""
    from hrcopt.scenario import load_scenario

    scenario = load_scenario(path)
    if not scenario.multi_turn:
        raise ScenarioError(f"{scenario.source}: task: expected a [task] table (units, flags, effects of the actions) to "
                            "play the task over iterations; this file describes one iteration (hrcopt run)")
    return with_run_parameters(scenario, units, durations, behaviour, iteration_time)


def with_run_parameters(scenario: "Scenario", units: int | None = None, durations: str | None = None,
                        behaviour: str | None = None, iteration_time: float | None = None) -> "Scenario":
    """``scenario`` with the options of the command line that change it for one run."""
    if units is None and durations is None and behaviour is None and iteration_time is None:
        return scenario
    return scenario.with_parameters(
        units=units,
        durations=_assignments(durations, "--durations") if durations is not None else None,
        behaviour=_assignments(behaviour, "--behaviour") if behaviour is not None else None,
        iteration_time=iteration_time,
    )


def metric_names(text: str | None, option: str = "--metrics") -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ScenarioError(f"{option}: expected comma-separated metric set names, got {text!r}")
    return names


def state_label(state: Mapping[str, Any]) -> str:
    """``done 2, wrong_cube`` for {'done': 2, 'wrong_cube': True, ...}."""
    return ", ".join([f"done {state['done']}"] + [k for k, v in state.items() if k != "done" and v is True])


def start_label(scenario: "Scenario", doc: Mapping[str, Any]) -> str:
    """``, from done 2`` when the document's play starts elsewhere than the first state."""
    return "" if doc["start"] == scenario.task.initial_state().describe() else f", from {state_label(doc['start'])}"


def figure_text(r: Mapping[str, Any], key: str, value: float, digits: int, unit: str = "", signed: bool = False) -> str:
    """``0.1621`` (exact) or ``0.1621 (se 0.0040, 95 % [0.1543, 0.1699])`` (Monte Carlo);
    ``signed``: ``+0.1621``, the interval's ends signed too."""
    number = (lambda x: _signed(x, digits)) if signed else (lambda x: f"{x:.{digits}f}")
    text = f"{number(value)}{unit}"
    if "standard_error" not in r:
        return text
    low, high = r["interval_95"][key]
    return f"{text} (se {r['standard_error'][key]:.{digits}f}, 95 % [{number(low)}, {number(high)}])"


def echo_simulation(scenario: "Scenario", doc: Mapping[str, Any], indent: str = "") -> None:
    """The text of a scenario's simulation document (``hrcopt simulate``, ``hrcopt run``): a
    Monte Carlo figure with its standard error and 95 % interval."""
    mode = "exact" if doc["exact"] else f"{doc['games']} paired games, seed {doc['seed']}"
    typer.echo(f"{indent}{doc['scenario']} ({scenario.source}): {doc['units']} units{start_label(scenario, doc)}, {mode}")
    width = max(len(n) for n in doc["results"])
    pad = indent + " " * (width + 4)
    for name, r in doc["results"].items():
        spread = f"std {r['std']:.2f}" + ("" if r["min"] is None else f", min {r['min']:g}, max {r['max']:g}")
        if "standard_error" in r:
            low, high = r["interval_95"]["mean"]
            time = f"{r['mean']:.2f} s (se {r['standard_error']['mean']:.2f}, 95 % [{low:.2f}, {high:.2f}]; {spread})"
        else:
            time = f"{r['mean']:.2f} s ({spread})"
        errors = (f"human errors {figure_text(r, 'human_errors', r['human_errors'], 4)}, "
                  f"error ratio {figure_text(r, 'error_ratio', r['error_ratio'], 4)}")
        measured = ", ".join(f"{metric_label(scenario, m)} {figure_text(r, m, v, 4, ' ' + scenario.declared_metrics[m].unit)}"
                             for m, v in r["measures"].items())
        if "standard_error" in r:
            typer.echo(f"{indent}  {name:<{width}}  mean time {time}")
            typer.echo(f"{pad}{errors}")
            if measured:
                typer.echo(f"{pad}{measured}")
        else:
            typer.echo(f"{indent}  {name:<{width}}  mean time {time}, {errors}" + (f", {measured}" if measured else ""))
    echo_ties(doc.get("ties", {}), indent)
    for row in doc["comparisons"]:
        first, second = row["robot"], row["baseline"]
        reduction, pct = row["human_error_reduction"], row["human_errors_change_pct"]
        typer.echo(f"{indent}  {first} against {second}: time improvement "
                   f"{figure_text(row, 'time_improvement', row['time_improvement'], 2, ' %')} (Eq. 16)")
        eq17 = "" if reduction is None else f"Eq. 17 ratio to I3 {figure_text(row, 'human_error_reduction', reduction, 2, ' %')}; "
        relative = "" if pct is None else figure_text(row, "human_errors_change_pct", pct, 2, " %", signed=True)
        relative = relative and (f", {relative}" if "standard_error" in row else f" ({relative})")
        typer.echo(f"{indent}  {first}: {eq17}human errors per task, {first} - {second}: "
                   f"{figure_text(row, 'human_errors_change', row['human_errors_change'], 4, signed=True)}{relative}")


def metric_label(scenario: "Scenario", name: str) -> str:
    """A metric's name, and for one the file declares with ``over_iterations = "max"`` that its
    value is a game's largest iteration's (``peak_exposure (largest iteration)``)."""
    declared = scenario.declared_metrics.get(name)
    return f"{name} (largest iteration)" if declared is not None and declared.largest else name


def _signed(x: float, digits: int) -> str:
    """``x`` with its sign, +0 for what rounds to 0 (never -0.0000)."""
    return f"{x if round(x, digits) != 0 else 0.0:+.{digits}f}"


def echo_robots(scenario: "Scenario", doc: Mapping[str, Any], names: Sequence[str]) -> None:
    """One line per robot: exact expected time, std, human errors and cost."""
    width = max(len(n) for n in names)
    objective = doc["objective"]
    costs = not (len(objective) == 1 and "time_to_completion" in objective and objective["time_to_completion"] == 1.0)
    for name in names:
        line = (f"  {name:<{width}}  expected time {doc['expected_time'][name]:.3f} s (std {doc['std_time'][name]:.3f}), "
                f"expected human errors {doc['expected_human_errors'][name]:.4f}")
        line += "".join(f", {metric_label(scenario, m)} {v:.4f}" for m, v in doc["expected_metrics"][name].items())
        if costs:
            line += f", expected cost {doc['expected_cost'][name]:.3f}"
        typer.echo(line)


def echo_ties(ties: Mapping[str, Sequence[Mapping[str, Any]]], indent: str = "") -> None:
    """One line per decision a tie decided, per robot: where, the tied actions and the value they
    share, each tied branch's exact value when it differs (the task's exact time with that
    branch taken there) and the rule that chose."""
    for name, rows in ties.items():
        for row in rows:
            seen = ", ".join(f"{k} {v}" for k, v in row["observed"].items()) or "first"
            shared = "utility" if "utility" in row else "expected_cost"
            line = (f"{indent}  tie {name}: {state_label(row['state'])}, after {seen}: {' or '.join(row['branches'])} "
                    f"({shared.replace('_', ' ')} {row[shared]:.4g})")
            if row["branch_value"] != shared:
                values = ", ".join(f"{a} {v:.3f} s" if isinstance(v, float) else f"{a} {v}" for a, v in row["branches"].items())
                line += f"; exact time with each: {values}"
            typer.echo(f"{line}; rule {row['rule']} chose {row['action']}")


def tie_text(tie: Mapping[str, Any], chosen: str) -> str:
    """``tie: wait U=0 = hand_tool U=0; rule first chose wait`` for a Decision's ``tie``."""
    branches = " = ".join(f"{a} U={u:.4g}" for a, u in tie["branches"].items())
    return f"tie: {branches}; rule {tie['rule']} chose {chosen}"


def objective_label(weights: Mapping[str, float]) -> str:
    return " + ".join(f"{eps:g}*{name}" for name, eps in weights.items())


def _fmt(values) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


@app.command("run")
def run_command(
    scenario: str = typer.Argument(..., help=SCENARIO_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """Make the decisions (Eq. 6) a scenario file describes, and run its simulation if it has one."""
    from hrcopt.scenario import load_scenario, run_document

    s = load_scenario(scenario)
    doc = run_document(s)
    if as_json:
        emit_json(doc)
        return
    typer.echo(f"scenario {doc['scenario']}: method {doc['method']}, strategy {doc['strategy']}, metrics {doc['metrics']}"
               f" ({doc['order']}: {', '.join(doc['agents'])})")
    for name, value in doc.get("quantities", {}).items():
        typer.echo(f"  {name} = {value}")
    for row in doc["decisions"]:
        given = ", ".join(f"{k} {v}" for k, v in row["given"].items())
        profile = row["profile"]
        chosen = ", ".join(f"{k} {v}" for k, v in profile.items() if k not in row["given"]) if profile else "a lottery"
        prefix = f"after {given}: " if given else ""
        typer.echo(f"  {prefix}{chosen}   utilities {_fmt(row['utilities'])}")
        if row.get("tie"):  # the tie of the agent that acts next: the first in order not observed
            typer.echo(f"      {tie_text(row['tie'], next(v for k, v in profile.items() if k not in row['given']))}")
        for eq in row.get("mixed", []):
            mix = "; ".join(f"{agent} " + ", ".join(f"{a} {p:.4g}" for a, p in probs.items() if p > 0)
                            for agent, probs in eq["probabilities"].items())
            typer.echo(f"      equilibrium: {mix}   utilities {_fmt(eq['utilities'])}")
    sim = doc.get("simulation")
    if sim:
        typer.echo("  simulation:")
        echo_simulation(s, sim, "  ")


POLICY_HELP = ("A policy file (hrcopt policy FILE --json > policy.json): that robot too, named after the file, its "
               "action at every decision as written; repeat it for several.")


def read_policies(scenario: "Scenario", paths: Sequence[str] | None) -> list[Any]:
    """The robots of the ``--policy`` files, on ``scenario``'s task (:meth:`Scenario.read_policy`)."""
    import json

    from hrcopt.files import read_text

    out = []
    for path in paths or ():
        text = read_text(path, ScenarioError, f"--policy: expected an existing policy file (hrcopt policy FILE --json), "
                                             f"got {path!r}", "JSON")
        try:
            document = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ScenarioError(f"--policy: {path}: expected JSON (hrcopt policy FILE --json), got {exc}") from None
        out.append(scenario.read_policy(document, path, Path(path).stem))
    return out


@app.command("policy")
def policy_command(
    scenario: str = typer.Argument(..., help=TASK_SCENARIO_HELP.split(";")[0] + "."),
    metrics: str | None = typer.Option(None, "--metrics", help="The robot: a metric set (the file's or a registered one; "
                                       "default: the file's) or 'optimal' (the Bellman method's, for the time)."),
    as_json: bool = typer.Option(False, "--json", help="Print the policy as one JSON document (hrcopt simulate --policy "
                                 "reads it back)."),
    as_csv: bool = typer.Option(False, "--csv", help="Print the policy as CSV, one row per decision."),
) -> None:
    """The robot's reaction at every state legal play reaches: the state at the iteration's start,
    the actions observed, its action, the value of each of its actions (Eq. 12's utility; the
    optimum's expected cost to complete) and, where a tie decided, each tied branch's exact
    value (the task's expected time with that branch taken there)."""
    import csv
    import io

    if as_json and as_csv:
        raise ScenarioError("--json, --csv: expected one output format")
    s = scenario_for_run(scenario)
    table = s.policy_table(metrics)
    if as_json:
        emit_json({"source": s.source, **table.document()})
        return
    rows = table.csv_rows()
    if as_csv:
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        typer.echo(out.getvalue(), nl=False)
        return
    typer.echo(f"{s.name} ({s.source}): {s.task.units} units, robot {table.name}; {table.value.replace('_', ' ')} of each "
               f"action, * the one taken")
    for r in table.rows:
        seen = ", ".join(f"{k} {v}" for k, v in r.observed.items()) or "first"
        cells = "  ".join(f"{'*' if a == r.action else ' '}{a} {v:.4g}" for a, v in r.values.items())
        typer.echo(f"  {state_label(r.state)}, after {seen}: {cells}")
        if r.tie is not None:
            typer.echo("      tie: " + ", ".join(f"{a} {v:.3f}" for a, v in r.tie["branches"].items())
                       + f" ({table.branch_value.replace('_', ' ')}); rule {r.tie['rule']} chose {r.action}")


@app.command("scenarios")
def scenarios_command(as_json: bool = typer.Option(False, "--json", help="Print one JSON document.")) -> None:
    """List the scenario files shipped with hrcopt."""
    from hrcopt.scenario import load_scenario, shipped_scenarios

    rows = []
    for name, path in shipped_scenarios().items():
        s = load_scenario(path)
        rows.append({"name": name, "path": str(path), "description": s.description})
    if as_json:
        emit_json(rows)
        return
    for row in rows:
        typer.echo(f"{row['name']:<24} {row['description']}")


@app.command("metrics")
def metrics_command(
    scenario: str | None = typer.Argument(None, help="A scenario file (or a shipped one's name): also list the metrics it "
                                          "declares ([metrics.NAME]) and its metric sets with their terms."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """The metric catalogue (Table 1 / Table S1) and the reward rules a scenario can name; given
    a scenario file, also its own metrics (what each measures, its unit, whether a game's value
    is the sum of its iterations' or the largest, whether a planning robot can minimise it) and
    its metric sets ({M}, {R}, {eps} of Eq. 7, term by term)."""
    from hrcopt.metrics import CATALOGUE, REWARD_RULES

    metrics = [{"name": m.name, "label": m.label, "task_types": list(m.task_types), "definition": m.definition,
                "measurable": m.measurable, "better": m.better, "unit": m.unit} for m in CATALOGUE.values()]
    rules = [{"name": r.name, "description": r.description, "parameters": dict(r.parameters),
              "quantities": list(r.quantities)} for r in REWARD_RULES.values()]
    own = None if scenario is None else _scenario_metrics(scenario)
    if as_json:
        emit_json({"metrics": metrics, "reward_rules": rules, **({} if own is None else {"scenario": own})})
        return
    typer.echo("metrics (* = measured on simulated tasks):")
    for m in metrics:
        typer.echo(f" {'*' if m['measurable'] else ' '} {m['name']:<26} {', '.join(m['task_types']):<36} {m['definition']}")
    typer.echo("reward rules:")
    for r in rules:
        typer.echo(f"   {r['name']:<22} {r['description']}")
    if own is None:
        return
    typer.echo(f"{own['name']} ({own['source']}): metrics it declares (* = an objective a planning robot can minimise):")
    for m in own["declared_metrics"]:
        over = "additive (sum over iterations)" if m["over_iterations"] == "sum" else "max (largest iteration)"
        typer.echo(f" {'*' if m['objective'] else ' '} {m['name']:<24} {m['of']} of {', '.join(m['agents'])}'s moves, "
                   f"in {m['unit']}, {over}, {m['better']} is better: {m['description']}")
    if not own["declared_metrics"]:
        typer.echo("   (none)")
    typer.echo(f"{own['name']}: metric sets (> = the file's):")
    for m in own["metric_sets"]:
        terms = "; ".join(f"{t['weight']:g} x {', '.join(t['metrics'])} by {t['rule'] or 'no rule (measured only)'}"
                          for t in m["terms"]) or "no term: R = 1"
        typer.echo(f" {'>' if m['default'] else ' '} {m['name']:<24} {terms}" + (f" ({m['description']})" if m["description"] else ""))


def _scenario_metrics(path: str) -> dict[str, Any]:
    """The metrics a scenario file declares and its metric sets, as plain data (``hrcopt metrics FILE``)."""
    from hrcopt.metrics import REWARD_RULES
    from hrcopt.scenario import load_scenario
    from hrcopt.scenario.rules import ComparisonRule

    s = load_scenario(path)

    def rule(r: Any) -> str | None:
        if r is None:
            return None
        if isinstance(r, ComparisonRule):
            return "cases"  # the file's own rule: its when / value cases
        return next((spec.name for spec in REWARD_RULES.values() if spec.factory is type(r)), type(r).__name__)

    declared = [{"name": n, "label": m.label, "description": m.definition, "of": m.measure.of,
                 "agents": list(m.measure.counted), "unit": m.unit, "over_iterations": "max" if m.largest else "sum",
                 "better": m.better, "objective": m.additive and m.measurable, "not_objective": m.not_additive or None}
                for n, m in s.declared_metrics.items()]
    sets = [{"name": n, "description": m.description, "default": n == s.metrics,
             "terms": [{"metrics": list(t.metrics), "weight": t.weight, "rule": rule(t.rule)} for t in m.terms]}
            for n, m in s.metric_sets.items()]
    return {"name": s.name, "source": s.source, "declared_metrics": declared, "metric_sets": sets}


@app.command("export-efg")
def export_efg_command(
    scenario: str = typer.Argument(..., help=SCENARIO_HELP),
    output: Path | None = typer.Option(None, "--output", "-o", help="Write the .efg file here (default: stdout)."),
    metrics: str | None = typer.Option(None, "--metrics", help="The metric set (default: the file's)."),
) -> None:
    """Export the scenario's iteration tree (PIEF) to Gambit's .efg format."""
    from hrcopt.interop.gambit import to_efg
    from hrcopt.scenario import load_scenario

    if output is not None:
        output_file(output, "--output")
    s = load_scenario(scenario)
    if s.method != "pief":
        raise ScenarioError(f"{s.source}: scenario.method: expected 'pief' to export a game tree, got {s.method!r}")
    if metrics is not None and metrics not in s.metric_sets:
        raise ScenarioError(f"{s.source}: --metrics: expected one of {', '.join(s.metric_sets)}, got {metrics!r}")
    tree = s.decision_function().game(s.iteration(metrics), s.metric_set(metrics))
    text = to_efg(tree, title=s.name, comment=s.description)
    if output is None:
        typer.echo(text, nl=False)
    else:
        from hrcopt.files import atomic_write

        atomic_write(output, lambda p: p.write_text(text, encoding="utf-8"))
        typer.echo(f"wrote {output}")
