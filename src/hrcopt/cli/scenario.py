"""``hrcopt run``, ``hrcopt scenarios``, ``hrcopt metrics`` and ``hrcopt export-efg``: tasks
written as scenario files (TOML), the metric catalogue of Table S1 and the export of an
iteration's tree to Gambit. Thin shells over :mod:`hrcopt.scenario`, :mod:`hrcopt.metrics` and
:mod:`hrcopt.interop.gambit`."""

from __future__ import annotations

from pathlib import Path

import typer

from hrcopt.cli.app import app, emit_json, output_file
from hrcopt.errors import ScenarioError
from hrcopt.metrics import CATALOGUE, REWARD_RULES
from hrcopt.scenario import load_scenario, shipped_scenarios

SCENARIO_HELP = "A scenario file (TOML), or the name of a shipped one (see `hrcopt scenarios`)."


def _fmt(values) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


@app.command("run")
def run_command(
    scenario: str = typer.Argument(..., help=SCENARIO_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """Make the decisions (Eq. 6) a scenario file describes, and run its simulation if it has one."""
    s = load_scenario(scenario)
    doc = s.run()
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
        for eq in row.get("mixed", []):
            mix = "; ".join(f"{agent} " + ", ".join(f"{a} {p:.4g}" for a, p in probs.items() if p > 0)
                            for agent, probs in eq["probabilities"].items())
            typer.echo(f"      equilibrium: {mix}   utilities {_fmt(eq['utilities'])}")
    sim = doc.get("simulation")
    if sim:
        typer.echo(f"  simulation: {sim['games']} games of {sim['cubes']} cubes, seed {sim['seed']}, "
                   f"{sim['policy']} against {sim['baseline']}")
        typer.echo(f"    mean time {sim['c3_mean']:.2f} s ({sim['policy']}) vs {sim['c1_mean']:.2f} s ({sim['baseline']}); "
                   f"time improvement {sim['time_improvement']:.2f} % (Eq. 16), "
                   f"human-error reduction {sim['human_error_reduction']:.2f} % (Eq. 17)")


@app.command("scenarios")
def scenarios_command(as_json: bool = typer.Option(False, "--json", help="Print one JSON document.")) -> None:
    """List the scenario files shipped with hrcopt."""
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
def metrics_command(as_json: bool = typer.Option(False, "--json", help="Print one JSON document.")) -> None:
    """The metric catalogue (Table 1 / Table S1) and the reward rules a scenario can name."""
    metrics = [{"name": m.name, "label": m.label, "task_types": list(m.task_types), "definition": m.definition,
                "measurable": m.measurable, "better": m.better, "unit": m.unit} for m in CATALOGUE.values()]
    rules = [{"name": r.name, "description": r.description, "parameters": dict(r.parameters),
              "quantities": list(r.quantities)} for r in REWARD_RULES.values()]
    if as_json:
        emit_json({"metrics": metrics, "reward_rules": rules})
        return
    typer.echo("metrics (* = measured on simulated tasks):")
    for m in metrics:
        typer.echo(f" {'*' if m['measurable'] else ' '} {m['name']:<26} {', '.join(m['task_types']):<36} {m['definition']}")
    typer.echo("reward rules:")
    for r in rules:
        typer.echo(f"   {r['name']:<22} {r['description']}")


@app.command("export-efg")
def export_efg_command(
    scenario: str = typer.Argument(..., help=SCENARIO_HELP),
    output: Path | None = typer.Option(None, "--output", "-o", help="Write the .efg file here (default: stdout)."),
    metrics: str | None = typer.Option(None, "--metrics", help="The metric set (default: the file's)."),
) -> None:
    """Export the scenario's iteration tree (PIEF) to Gambit's .efg format."""
    from hrcopt.interop.gambit import to_efg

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
