"""Tables and figures of a study (Sec. 5.3.3) from :mod:`hrcopt.study.analysis` results:
Table 3 per session (measured case against the deduced other case) and Figure 5 (mean and
standard deviation of the task time per puzzle), as CSV, Markdown, PNG and SVG."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from hrcopt.files import atomic_write, whole_folder
from hrcopt.study.analysis import CaseRun, PuzzleTimes, SessionComparison
from hrcopt.study.plays import PUZZLE_TASK
from hrcopt.tasks.assembly import PAPER_METRIC_SETS

ACTION_NAMES = {"g": "good", "w": "wait", "b": "bad", "c": "correct"}


def table3_rows(comparisons: Sequence[SessionComparison]) -> list[dict]:
    """One row per iteration of each run (long format)."""
    rows = []
    for c in comparisons:
        for role, run in (("measured", c.measured), ("deduced", c.deduced)):
            for k, it in enumerate(run.iterations, start=1):
                rows.append({"session_id": c.session_id, "participant_id": c.participant_id, "puzzle_id": c.puzzle_id,
                             "kind": c.kind, "cubes": c.cubes, "role": role, "case": run.case, "iteration": k,
                             "human_action": it.human, "robot_action": it.robot or "", "iteration_time_s": it.time,
                             "assumed": role == "deduced" and k > len(c.measured.iterations)})
    return rows


def session_rows(comparisons: Sequence[SessionComparison]) -> list[dict]:
    """One row per session: the totals of Table 3."""
    return [{"session_id": c.session_id, "participant_id": c.participant_id, "puzzle_id": c.puzzle_id, "kind": c.kind,
             "cubes": c.cubes, "human_actions": c.human_actions, "measured_case": c.measured.case,
             "measured_iterations": len(c.measured.iterations), "measured_total_s": c.measured.total_time_s,
             "deduced_case": c.deduced.case, "deduced_iterations": len(c.deduced.iterations),
             "deduced_total_s": c.deduced.total_time_s, "deduced_assumed_actions": c.deduced.assumed_actions,
             "wall_clock_s": round(c.wall_time_s, 3), "replay_agrees": c.replay_agrees} for c in comparisons]


def figure5_rows(times: Sequence[PuzzleTimes]) -> list[dict]:
    return [{"puzzle_id": t.puzzle_id, "sessions": t.sessions, "measured_case": t.measured_case,
             "measured_mean_s": t.measured_mean_s, "measured_std_s": t.measured_std_s, "deduced_case": t.deduced_case,
             "deduced_mean_s": t.deduced_mean_s, "deduced_std_s": t.deduced_std_s} for t in times]


def _named(action: str) -> str:
    """The puzzle's ``g`` as ``good (g)``; a task's action by its own name."""
    return f"{ACTION_NAMES[action]} ({action})" if action in ACTION_NAMES else action


def _run_markdown(run: CaseRun, width: int) -> list[str]:
    cells = lambda f: [f(i) for i in run.iterations] + [""] * (width - len(run.iterations))  # noqa: E731
    return [
        f"| {run.case} | Human actions | " + " | ".join(cells(lambda i: _named(i.human))) + " | |",
        "| | Robot reactions | " + " | ".join(cells(lambda i: _named(i.robot) if i.robot else "-")) + " | |",
        "| | Iteration time | " + " | ".join(cells(lambda i: f"{i.time:g} s")) + f" | {run.total_time_s:g} |",
    ]


def table3_markdown(c: SessionComparison) -> str:
    """Table 3 of the paper's layout for one session."""
    width = max(len(c.measured.iterations), len(c.deduced.iterations))
    head = "| Case | | " + " | ".join(f"Iteration {k}" for k in range(1, width + 1)) + " | Total time (s) |"
    rule = "|" + "---|" * (width + 3)
    size = f"{c.cubes} cubes" if c.task == PUZZLE_TASK else f"task {c.task}, {c.cubes} units"
    lines = [f"### Session {c.session_id} ({c.participant_id}, {c.puzzle_id}, {size}, {c.kind})", "", head, rule,
             *_run_markdown(c.deduced, width), *_run_markdown(c.measured, width), ""]
    if c.deduced.assumed_actions:
        lines.append(f"The deduced run assumes {c.deduced.assumed_actions} more good human action(s) after the recorded ones.")
    lines.append(f"Measured {c.measured.case}: {c.measured.total_time_s:g} s; deduced {c.deduced.case}: {c.deduced.total_time_s:g} s; "
                 f"wall clock of the session: {c.wall_time_s:.1f} s.")
    return "\n".join(lines) + "\n"


def _write_csv(path: Path, rows: list[dict], columns: Sequence[str]) -> Path:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(columns))
            writer.writeheader()
            writer.writerows(rows)

    return atomic_write(path, write)


#: one colour per case; a deduced run is the same colour, hatched
CASE_COLOURS = dict(zip(PAPER_METRIC_SETS, ("#1f77b4", "#d95f02", "#1b9e77")))
#: the gid of the artist that marks the figure's maximum (as in :mod:`hrcopt.tasks.assembly.figures`)
MAXIMUM = "maximum"


#: the gid of Figure 5's label of its maximum
MAXIMUM_LABEL = "maximum_label"


def figure5(times: Sequence[PuzzleTimes]):  # noqa: ANN201 - a matplotlib Figure
    """Figure 5: bars of the mean task time per puzzle, measured and deduced, std as error bars.
    Each bar has its own case's colour (deduced ones hatched), so that a study mixing C1 and C2
    sessions says which is which in every group; the legend lists each (role, case) once. The
    largest mean is marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(max(4.5, 1.6 * len(times) + 2), 3.8), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    width = 0.38
    legend: dict[tuple[str, str], Patch] = {}
    bars = []
    for x, t in enumerate(times):
        for offset, role, case, mean, std in ((-width / 2, "measured", t.measured_case, t.measured_mean_s, t.measured_std_s),
                                              (width / 2, "deduced", t.deduced_case, t.deduced_mean_s, t.deduced_std_s)):
            colour, hatch = CASE_COLOURS.get(case, "#777777"), ("//" if role == "deduced" else None)
            ax.bar([x + offset], [mean], width, yerr=[std], capsize=4, color=colour, hatch=hatch, edgecolor="k", lw=0.5)
            bars.append((x + offset, mean, std, f"{role} {case}"))
            legend.setdefault((role, case), Patch(facecolor=colour, hatch=hatch, edgecolor="k", label=f"{role} ({case})"))
    if times:
        ax.set_xticks(range(len(times)), [f"{t.puzzle_id}\n(n={t.sessions}, {t.measured_case} vs {t.deduced_case})" for t in times],
                      fontsize=8)
        ax.legend(handles=list(legend.values()), fontsize=8)
        x, y, std, what = max(bars, key=lambda b: b[1])
        ax.plot([x], [y], "*", color="#d62728", markeredgecolor="k", markersize=14, zorder=5, gid=MAXIMUM)
        # above the error bar's cap and the star (a label at the star was struck through by it)
        ax.annotate(f"maximum {y:.1f} s ({what})", xy=(x, y + std), xytext=(0, 10), textcoords="offset points", ha="center",
                    va="bottom", fontsize=8, gid=MAXIMUM_LABEL)
        ax.set_ylim(0, max(b[1] + b[2] for b in bars) * 1.35 + 1)
    else:
        ax.text(0.5, 0.5, "no finished session", ha="center", va="center", transform=ax.transAxes)
    ax.set_ylabel("task time (s)")
    ax.set_title("Figure 5: task time per puzzle\nmeasured against deduced (mean and std, ddof=0)", fontsize=9)
    return fig


def plot_figure5(times: Sequence[PuzzleTimes], out_stem: Path, formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """Write :func:`figure5` in each format (through a temporary file and a rename)."""
    fig = figure5(times)
    return [atomic_write(out_stem.with_suffix(f".{f}"), lambda p, f=f: fig.savefig(p, format=f)) for f in formats]


def write_study_report(comparisons: Sequence[SessionComparison], times: Sequence[PuzzleTimes], out: str | Path) -> list[Path]:
    """Write table3.csv (long), sessions.csv (totals), table3.md, figure5.csv/.png/.svg into
    ``out``, as a whole (:func:`hrcopt.files.whole_folder`); return their paths."""
    with whole_folder(out) as new:
        paths = _write_study_report(comparisons, times, new.path)
    return new.final(paths)


def _write_study_report(comparisons: Sequence[SessionComparison], times: Sequence[PuzzleTimes], out: Path) -> list[Path]:
    t3 = table3_rows(comparisons)
    sessions = session_rows(comparisons)
    f5 = figure5_rows(times)
    paths = [
        _write_csv(out / "table3.csv", t3, t3[0].keys() if t3 else ["session_id", "role", "case", "iteration", "human_action", "robot_action", "iteration_time_s"]),
        _write_csv(out / "sessions.csv", sessions, sessions[0].keys() if sessions else ["session_id", "measured_total_s", "deduced_total_s"]),
        _write_csv(out / "figure5.csv", f5, f5[0].keys() if f5 else ["puzzle_id", "measured_mean_s", "deduced_mean_s"]),
    ]
    text = "# Table 3 per session: measured against deduced\n\n" + "\n".join(table3_markdown(c) for c in comparisons)
    paths.append(atomic_write(out / "table3.md", lambda p: p.write_text(text, encoding="utf-8")))
    paths += plot_figure5(times, out / "figure5")
    return paths
