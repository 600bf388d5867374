"""The report of a fitted human model (:mod:`hrcopt.study.fit`) and of its predictions
(:mod:`hrcopt.study.predict`): the model file, tables (Markdown, CSV) and figures. Nothing here
recomputes a result: it lays out what the fit found.

Files of ``hrcopt study fit --out DIR``: ``model.json`` (the human model that the other
commands read, with the fit's checks), ``fit.md`` (the tables), ``population.csv``,
``participants.csv``, ``durations.csv``, ``learning.csv``, ``checks.csv``, and the figures
``probabilities``, ``durations``, ``learning`` and ``checks`` (PNG and SVG).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy import stats

from hrcopt.files import atomic_write, whole_folder
from hrcopt.report.study import _write_csv

__all__ = ["fit_markdown", "predict_markdown", "write_fit_report", "write_json"]

FORMATS = ("png", "svg")


def write_json(path: Path, document: Any) -> Path:
    """``document`` as JSON, written through a temporary file and a rename."""
    text = json.dumps(document, indent=1, allow_nan=False)
    return atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"))


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    return [atomic_write(stem.with_suffix(f".{f}"), lambda p, f=f: fig.savefig(p, format=f)) for f in formats]


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


# -- tables ------------------------------------------------------------------------------------
def fit_markdown(fit) -> str:  # noqa: ANN001 - a StudyFit
    """The fit's tables in Markdown: the population, its concentration, the participants, the
    durations, the learning tests and the posterior-predictive checks."""
    level = f"{100 * fit.level:g} %"
    src = fit.source
    lines = ["# The human model fitted to the study", "",
             f"{src['participants']} participants, {src['sessions']} sessions, {src['turns']} turns "
             f"({src['turns_counted']} counted: {src['turns_without_every_action']} turns left some action impossible, "
             f"{src['timeouts']} ran out of time and count as passes). Credible intervals: {level}.", "",
             "## Population (hierarchical Dirichlet-multinomial)", "",
             f"| action | mean probability | {level} interval | a new participant ({level}) |", "|---|---|---|---|"]
    for r in fit.population_rows():
        lines.append(f"| {r['action']} | {r['mean']:.3f} | {r['mean_lower']:.3f} - {r['mean_upper']:.3f} | "
                     f"{r['new_participant_lower']:.3f} - {r['new_participant_upper']:.3f} |")
    c = fit.concentration()
    lines += ["", f"Concentration A = sum(alpha) (how alike the participants are): median {c['median']:.2f}, "
              f"{level} interval {c['lower']:.2f} - {c['upper']:.2f}. Importance sampling: effective sample size "
              f"{fit.posterior.ess:.0f} of {fit.posterior.proposal_draws}.", "", "## Participants", "",
              "| participant | turns | counted | " + " | ".join(f"P({a})" for a in fit.actions) + " |",
              "|---|---|---|" + "---|" * len(fit.actions)]
    for r in fit.participant_rows():
        cells = [f"{r[f'p_{a}']:.2f} ({r[f'p_{a}_lower']:.2f} - {r[f'p_{a}_upper']:.2f})" for a in fit.actions]
        lines.append(f"| {r['participant']} | {r['turns']} | {r['turns_counted']} | " + " | ".join(cells) + " |")
    lines += ["", "## Durations (lognormal per action, moves played in time)", "",
              f"| action | n | at the limit | median (s) | mean (s) | mu ({level}) | sigma ({level}) | KS | p (bootstrap) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for a, d in fit.durations.items():
        p = "n/a" if math.isnan(d.ks_pvalue) else f"{d.ks_pvalue:.3f}"
        lines.append(f"| {a} | {d.n} | {d.censored} | {d.median_s:.2f} | {d.mean_s:.2f} | {d.mu:.3f} ({d.mu_interval[0]:.3f} - "
                     f"{d.mu_interval[1]:.3f}) | {d.sigma:.3f} ({d.sigma_interval[0]:.3f} - {d.sigma_interval[1]:.3f}) | "
                     f"{d.ks:.3f} | {p} |")
    for a, why in fit.durations_skipped.items():
        lines.append(f"| {a} | not fitted: {why} | | | | | | | |")
    lines += ["", "## Learning across a session", "",
              "| P of | against | slope per step | permutation p | turns | participants |", "|---|---|---|---|---|---|"]
    for t in fit.learning:
        p = t.verdict if t.p_value is None else f"{t.p_value:.3f}"
        lines.append(f"| {t.action} | {t.against} | {t.slope:+.4f} | {p} | {t.turns} | {t.participants} |")
    lines += ["", "## Posterior-predictive checks", "", "| statistic | observed | replicated (mean, interval) | p |",
              "|---|---|---|---|"]
    for ch in fit.checks:
        lines.append(f"| {ch.name} | {ch.observed:.3f} | {ch.replicated_mean:.3f} ({ch.replicated_interval[0]:.3f} - "
                     f"{ch.replicated_interval[1]:.3f}) | {ch.p_value:.3f} |")
    return "\n".join(lines) + "\n"


def predict_markdown(prediction) -> str:  # noqa: ANN001 - a Prediction
    """The prediction as one Markdown table per puzzle."""
    level = f"{100 * prediction.level:g} %"
    lines = ["# Predicted task time and human errors", "",
             f"Population mean: its {level} credible interval over the population's uncertainty; participant: the "
             f"{level} interval of the participants' expected times. Saved: against C1, participant by participant.", ""]
    for p in prediction.puzzles:
        lines += [f"## {p['id']} ({p['cubes']} cubes)", "",
                  "| robot | expected time (s) | population mean | participants | saved vs C1 (s) | human errors |",
                  "|---|---|---|---|---|---|"]
        for r in prediction.rows():
            if r["puzzle"] != p["id"]:
                continue
            saved = f"{r['saved_vs_C1_s']:.1f} ({r['saved_vs_C1_low']:.1f} - {r['saved_vs_C1_high']:.1f})" if "saved_vs_C1_s" in r else "-"
            lines.append(f"| {r['robot']} | {r['time_s']:.1f} | {r['time_s_population_low']:.1f} - {r['time_s_population_high']:.1f} | "
                         f"{r['time_s_participant_low']:.1f} - {r['time_s_participant_high']:.1f} | {saved} | "
                         f"{r['human_errors']:.2f} ({r['human_errors_population_low']:.2f} - {r['human_errors_population_high']:.2f}) |")
        lines.append("")
    return "\n".join(lines)


# -- figures ------------------------------------------------------------------------------------------
def probabilities_figure(fit) -> Figure:  # noqa: ANN001
    """Each participant's posterior mean and interval per action, the population's mean and its
    interval as a band."""
    K = len(fit.actions)
    P = len(fit.participant_ids)
    fig = _figure(3.2 * K, max(2.5, 0.22 * P + 1.2))
    rows = fit.population_rows()
    for k, a in enumerate(fit.actions):
        ax = fig.add_subplot(1, K, k + 1)
        y = np.arange(P)
        lo, hi = fit.participant_interval[0, :, k], fit.participant_interval[1, :, k]
        ax.axvspan(rows[k]["mean_lower"], rows[k]["mean_upper"], color="#bbbbbb", alpha=0.5,
                   label=f"population mean, {100 * fit.level:g} % interval")
        ax.axvline(rows[k]["mean"], color="0.3", lw=1, label="population mean")
        ax.errorbar(fit.participant_mean[:, k], y, xerr=[fit.participant_mean[:, k] - lo, hi - fit.participant_mean[:, k]],
                    fmt="o", ms=3, color="#1f77b4", lw=1, label="participant, mean and interval")
        ax.set_xlim(0, 1)
        ax.set_yticks(y, fit.participant_ids if P <= 40 else [""] * P, fontsize=6)
        ax.invert_yaxis()
        ax.set_xlabel(f"P({a})")
        ax.set_title(f"P({a}): {rows[k]['mean']:.2f}", fontsize=9)
        if k == 0:  # below the panels: inside one it hid a participant's interval
            handles, labels = ax.get_legend_handles_labels()
            fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncols=3, frameon=False)
    fig.suptitle(f"Action probabilities ({100 * fit.level:g} % credible intervals)", fontsize=10)
    return fig


def durations_figure(fit) -> Figure:  # noqa: ANN001
    """Per action: the histogram of the durations with the fitted lognormal's density, and its
    quantile-quantile plot on the log scale."""
    actions = list(fit.durations)
    fig = _figure(3.0 * max(1, len(actions)), 5.2)
    for k, a in enumerate(actions):
        d = fit.durations[a]
        moves = np.array([t.duration_s for t in fit.data.turns if t.action == a and not t.timed_out and t.duration_s
                          and t.duration_s > 0])
        ax = fig.add_subplot(2, max(1, len(actions)), k + 1)
        ax.hist(moves, bins=min(30, max(5, moves.size // 5)), density=True, color="#9ecae1", edgecolor="k", lw=0.3)
        x = np.linspace(max(1e-3, moves.min() * 0.5), moves.max() * 1.1, 200)
        ax.plot(x, stats.lognorm.pdf(x, d.sigma, scale=math.exp(d.mu)), color="#d62728", lw=1.2)
        ax.set_title(f"{a}: median {d.median_s:.1f} s, sigma {d.sigma:.2f}", fontsize=8)
        ax.set_xlabel("duration (s)")
        qq = fig.add_subplot(2, max(1, len(actions)), len(actions) + k + 1)
        logs = np.sort(np.log(moves))
        theory = d.mu + d.sigma * stats.norm.ppf((np.arange(1, logs.size + 1) - 0.5) / logs.size)
        qq.plot(theory, logs, ".", ms=3)
        qq.plot(theory, theory, "k-", lw=0.8)
        qq.set_xlabel("fitted log quantile")
        qq.set_ylabel("observed log duration")
        qq.set_title(f"KS {d.ks:.3f}, p {d.ks_pvalue:.2f}", fontsize=8)
    fig.suptitle("Durations: histogram with the fitted lognormal, and Q-Q plot", fontsize=10)
    return fig


def learning_figure(fit) -> Figure:  # noqa: ANN001
    """The share of the learning test's action by turn index and by puzzle order, with Jeffreys
    intervals per value."""
    fig = _figure(7.5, 3.0)
    for k, t in enumerate(fit.learning):
        ax = fig.add_subplot(1, len(fit.learning), k + 1)
        values = np.array([v for v, n, _ in t.by_value if n])
        n = np.array([n for _, n, _ in t.by_value if n])
        hits = np.array([h for _, n, h in t.by_value if n])
        share = hits / n
        lo = stats.beta.ppf(0.05, hits + 0.5, n - hits + 0.5)
        hi = stats.beta.ppf(0.95, hits + 0.5, n - hits + 0.5)
        ax.errorbar(values, share, yerr=[np.maximum(share - lo, 0), np.maximum(hi - share, 0)], fmt="o-", ms=3, lw=1)
        ax.set_ylim(0, 1)
        ax.set_xlabel("turn within the puzzle" if t.against == "turn" else "puzzle order")
        ax.set_ylabel(f"share of {t.action}")
        ax.set_title(f"slope {t.slope:+.3f} per step, {t.verdict}", fontsize=8)
    fig.suptitle(f"Learning: does P({fit.learning[0].action}) change during the protocol?", fontsize=10)
    return fig


def checks_figure(fit) -> Figure:  # noqa: ANN001
    """Each posterior-predictive check: the replicated statistic's histogram, the observed value."""
    checks = list(fit.checks)
    fig = _figure(2.6 * len(checks), 2.6)
    for k, ch in enumerate(checks):
        ax = fig.add_subplot(1, len(checks), k + 1)
        ax.hist(ch.replicated, bins=30, color="#c7e9c0", edgecolor="k", lw=0.3)
        ax.axvline(ch.observed, color="#d62728", lw=1.5)
        ax.set_title(f"{ch.name}\np = {ch.p_value:.2f}", fontsize=8)
    fig.suptitle("Posterior-predictive checks (red: observed)", fontsize=10)
    return fig


def write_fit_report(fit, out: str | Path, figures: bool = True) -> list[Path]:  # noqa: ANN001
    """Write the files of the module docstring into ``out``, as a whole (:func:`hrcopt.files.whole_folder`);
    return their paths."""
    with whole_folder(out) as new:
        paths = _write_fit_report(fit, new.path, figures)
    return new.final(paths)


def _write_fit_report(fit, out: Path, figures: bool) -> list[Path]:  # noqa: ANN001
    paths = [write_json(out / "model.json", fit.document())]
    population = fit.population_rows()
    participants = fit.participant_rows()
    durations = [{"action": d.action, "n": d.n, "censored_at_limit": d.censored, "truncated_at_limit": d.truncated,
                  "mu": d.mu, "mu_lower": d.mu_interval[0], "mu_upper": d.mu_interval[1], "sigma": d.sigma,
                  "sigma_lower": d.sigma_interval[0], "sigma_upper": d.sigma_interval[1], "median_s": d.median_s,
                  "mean_s": d.mean_s, "mean_s_lower": d.mean_interval[0], "mean_s_upper": d.mean_interval[1], "level": d.level,
                  "ks": d.ks, "ks_p_value": d.ks_pvalue, "bootstrap": d.bootstrap} for d in fit.durations.values()]
    learning = [{k: v for k, v in t.document().items() if k != "by_value"} for t in fit.learning]
    checks = [{"name": c.name, "observed": c.observed, "replicated_mean": c.replicated_mean,
               "replicated_lower": c.replicated_interval[0], "replicated_upper": c.replicated_interval[1], "p_value": c.p_value,
               "description": c.description} for c in fit.checks]
    duration_columns = ["action", "n", "censored_at_limit", "truncated_at_limit", "mu", "mu_lower", "mu_upper", "sigma",
                        "sigma_lower", "sigma_upper", "median_s", "mean_s", "mean_s_lower", "mean_s_upper", "level", "ks",
                        "ks_p_value", "bootstrap"]
    for name, rows in (("population", population), ("participants", participants), ("durations", durations),
                       ("learning", learning), ("checks", checks)):
        columns = list(rows[0].keys()) if rows else duration_columns  # only the durations may have no row
        paths.append(_write_csv(out / f"{name}.csv", rows, columns))
    text = fit_markdown(fit)
    paths.append(atomic_write(out / "fit.md", lambda p: p.write_text(text, encoding="utf-8")))
    if figures:
        paths += _save(probabilities_figure(fit), out / "probabilities")
        if fit.durations:
            paths += _save(durations_figure(fit), out / "durations")
        paths += _save(learning_figure(fit), out / "learning")
        paths += _save(checks_figure(fit), out / "checks")
    return paths
