"""``hrcopt play``, ``hrcopt serve``, ``hrcopt study export`` and ``hrcopt study report``: the
real collaboration sessions of Sec. 5.3 in a terminal or a browser, their data and Table 3 /
Figure 5. Thin shells over :mod:`hrcopt.study` and :mod:`hrcopt.service`."""

import sys
import time
from pathlib import Path

import typer

from hrcopt.cli.app import I1_HELP, I2_HELP, PLAIN_HELP, app, emit_json, existing_db, human_model_file, output_folder, study_case
from hrcopt.errors import HrcoptError, InvalidDurationError

study_app = typer.Typer(help="Study data: export the tables, report Table 3 and Figure 5.", no_args_is_help=True,
                        rich_markup_mode=PLAIN_HELP)
app.add_typer(study_app, name="study")

CASE_HELP = "The robot's case: C1 (state of the art), C2 (Eq. 13, the paper's study, the default), C3 (Eq. 14, needs --i1 --i2)."
DELAY_HELP = "Seconds before the robot's answer shows (the accounted robot time stays as set), or 'real' for the accounted time."
SCENARIO_HELP = "A scenario file (repeatable): registers its task, the one the sessions (or the model) played."


def scenario_tasks(paths: list[str] | None) -> None:
    """Read each scenario file of a ``--scenario`` option, which registers its task by its name."""
    from hrcopt.scenario import load_scenario

    for path in paths or ():
        load_scenario(path)


def _delay(value: str) -> float | None:
    if value.strip().lower() == "real":
        return None
    try:
        return float(value)
    except ValueError:
        raise InvalidDurationError(f"--robot-delay must be a number of seconds or 'real', got {value!r}") from None


@app.command()
def serve(
    host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on (loopback by default)."),
    port: int = typer.Option(8000, "--port", help="TCP port."),
    db: Path = typer.Option(Path("study.sqlite"), "--db", help="The study's SQLite file (created if missing)."),
    token: str | None = typer.Option(None, "--token", envvar="HRCOPT_STUDY_TOKEN",
                                     help="Experimenter token (default: a random one, printed at start)."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help="A directory of extra puzzle .toml files (same id replaces)."),
    robot_delay: str = typer.Option("1", "--robot-delay", help=DELAY_HELP),
    scenario: list[str] | None = typer.Option(None, "--scenario", help="A scenario file (repeatable): its task is served by its "
                                              "name, to participants of it (the participant page plays it) and POST /v1/decide."),
    model: Path | None = typer.Option(None, "--model", help="A human-model file (hrcopt study fit): the human of C3 robots "
                                                           "(and of decisions) whose participant or request gives none."),
    workers: int = typer.Option(1, "--workers", help="Server processes sharing the port (1 or more; Linux): each serves "
                                                     "every endpoint; turns are committed to the one database."),
    allowed_host: list[str] | None = typer.Option(None, "--allowed-host", help="A name the server answers to beyond its "
                                                  "address and this machine's names (repeatable; checked when --host is "
                                                  "not loopback)."),
) -> None:
    """Serve the participant page (/), the experimenter page (/experimenter) and POST /v1/decide."""
    import ipaddress
    import socket

    import uvicorn

    from hrcopt.service import create_app
    from hrcopt.service.workers import check_workers, listening_sockets, server_names, settle_collector, supervise
    from hrcopt.study.puzzles import load_puzzles

    if not 0 < port < 65536:
        raise HrcoptError(f"--port must be in 1..65535, got {port}")
    check_workers(workers)
    human = None
    if model is not None:
        human = human_model_file(model)
    # first: a port in use is said before anything is printed or created
    listening = listening_sockets(host, port, workers)
    extra = load_puzzles(puzzles)
    names = server_names(host, allowed_host or ())
    application = create_app(db, token, extra, _delay(robot_delay), scenario or (), human, workers, names)
    shown = f"[{host}]" if ":" in host else host
    processes = "" if workers == 1 else f", {workers} worker processes"
    typer.echo(f"hrcopt study service on http://{shown}:{port}/  (database {db}, WAL{processes})")
    typer.echo(f"  participant page: http://{shown}:{port}/")
    typer.echo(f"  experimenter page: http://{shown}:{port}/experimenter#token={application.state.token}")
    typer.echo(f"  experimenter token: {application.state.token}")
    typer.echo(f"  API description (OpenAPI): http://{shown}:{port}/openapi.json")
    if human is not None:
        typer.echo(f"  human model: {', '.join(f'P({a}) = {p:.4f}' for a, p in human.probabilities.items())} (from {model})")
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = host == "localhost"
    if not loopback:
        typer.echo(f"hrcopt: warning: listening on {host}, not loopback: anyone who can reach it can call /v1/decide", err=True)
        typer.echo(f"  answers to the Host names {', '.join(names or ())} (add one with --allowed-host)")
    sys.stdout.flush()
    kwargs = {}
    try:
        import httptools  # noqa: F401
        import uvloop  # noqa: F401
    except ImportError:  # uvicorn's defaults
        pass
    else:  # outside the try: a transport that no longer imports is an error, not a quiet fallback
        from hrcopt.service.transport import CoalescingHttpToolsProtocol  # each answer in one write

        kwargs = {"loop": "uvloop", "http": CoalescingHttpToolsProtocol}

    def run(app, sock: socket.socket) -> None:  # noqa: ANN001 - the service's ASGI app
        server = uvicorn.Server(uvicorn.Config(app, host=host, port=port, log_level="warning", access_log=False, **kwargs))
        settle_collector()
        server.run(sockets=[sock])

    if workers == 1:
        run(application, listening[0])
        return
    # Each worker opens the database itself: no SQLite connection may cross a fork.
    chosen_token = application.state.token
    application.state.store.close()
    del application
    status = supervise(listening, lambda sock: run(create_app(db, chosen_token, extra, _delay(robot_delay), scenario or (), human,
                                                              workers, names), sock))
    if status:
        raise typer.Exit(status)


def _read_move(limit: float) -> str | None:
    """A line from stdin within ``limit`` seconds (None: the time ran out); EOF raises EOFError."""
    import select

    try:
        fd = sys.stdin.fileno()
    except (AttributeError, OSError, ValueError):
        fd = None
    if fd is not None:
        ready, _, _ = select.select([sys.stdin], [], [], limit)
        if not ready:
            return None
    line = sys.stdin.readline()
    if line == "":
        raise EOFError
    return line.strip()


def _position_text(state: dict) -> str:
    """The board and the free cubes, or the task's state and the human's possible actions."""
    task = state.get("task_state")
    if task is not None:
        flags = ", ".join(f"{f['label']}: {'yes' if f['set'] else 'no'}" for f in task["flags"])
        actions = "\n".join(f"    {a['name']}: {a['description']}" for a in task["actions"] if a["legal"])
        return f"  done: {task['done']} of {task['units']}" + (f" ({flags})" if flags else "") + f"\n  your actions:\n{actions}"
    by_slot = {p["slot"]: p["cube"] for p in state["board"]["positions"]}
    slots = " ".join(f"[{s}: {by_slot.get(s, '.')}]" for s in state["puzzle"]["slots"])
    return f"  board: {slots}\n  free cubes: {', '.join(state['board']['free_cubes']) or 'none'}"


@app.command()
def play(
    puzzle: str = typer.Option("puzzle-2", "--puzzle", help="The puzzle id (see the files in hrcopt/data/puzzles)."),
    case: str | None = typer.Option(None, "--case", help=CASE_HELP + " A task: its metric set (default: its file's)."),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " For C3."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " For C3."),
    human_time: str = typer.Option("20,0,20", "--human-time", help="Accounted human durations g,w,b (s)."),
    robot_time: str = typer.Option("60,20,60", "--robot-time", help="Accounted robot durations g,w,c (s)."),
    turn_limit: float = typer.Option(20.0, "--turn-limit", help="Seconds per human turn; a turn not played in time is a pass."),
    robot_delay: str = typer.Option("1", "--robot-delay", help=DELAY_HELP),
    db: Path | None = typer.Option(None, "--db", help="Record into this SQLite file (default: not kept)."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help="A directory of extra puzzle .toml files."),
    session: str | None = typer.Option(None, "--session", help="Resume this open session of --db (its own settings apply)."),
    scenario: Path | None = typer.Option(None, "--scenario", help="Play this scenario file's task instead of a puzzle (its "
                                                                  "[task] table; the durations are the file's)."),
) -> None:
    """Play one puzzle (or a scenario's task) with the robot in the terminal: type 'CUBE SLOT'
    (e.g. 'blue A') or 'pass'; in a task, one of your actions by its name."""
    from hrcopt.report.study import table3_markdown
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore, load_puzzles
    from hrcopt.study.analysis import compare_session
    from hrcopt.study.plays import TaskSetting

    if session is not None and db is None:
        raise HrcoptError("--session needs --db, the study file that holds the session")
    task = None
    if scenario is not None:
        from hrcopt.scenario import load_scenario

        task = load_scenario(scenario)
        if not task.multi_turn:
            raise HrcoptError(f"{scenario}: a study plays a task of several turns; the file has no [task] table")
    study = Study(StudyStore(existing_db(db) if session is not None else (db if db is not None else ":memory:")), load_puzzles(puzzles))
    if session is None:
        if task is not None:
            setting = TaskSetting(task.name, case or task.metrics)
        else:
            setting = RobotSetting.build(study_case(case), human_time, robot_time, i1, i2)
        participant = study.create_participant(StudySettings(setting, turn_limit, _delay(robot_delay)), [puzzle], sessions=1)
        sid = participant["sessions"][0]["id"]
    else:
        sid = session
    state = study.start(sid)
    turn_limit = state["turn_limit_s"]
    shown = state.get("task_state")
    what = (f"{shown['description']} ({shown['units']} to do)" if shown is not None else
            f"{state['puzzle']['name']} ({state['puzzle']['size']} cubes, slots {', '.join(state['puzzle']['slots'])})")
    typer.echo(f"{what}; robot case {state['case']}; participant {state['participant_id']}, session {sid}"
               + (f", resumed at turn {state['next_turn']}" if session is not None else ""))
    typer.echo("Each turn: type one of your actions by its name. A turn not played in time is a pass." if shown is not None else
               "Each turn: type a cube and a slot (e.g. 'blue A'), or 'pass'. A turn not played in time is a pass.")
    thing = "task" if shown is not None else "puzzle"
    while state["status"] != "finished":
        typer.echo(f"\nTurn {state['next_turn']}, task time {state['task_time_s']:g} s")
        typer.echo(_position_text(state))
        left = turn_limit if state["turn_time_left_s"] is None else state["turn_time_left_s"]  # the server's deadline
        typer.echo(f"Your move ({left:.0f} s): ", nl=False)
        sys.stdout.flush()
        try:
            line = _read_move(left + 1.0)
        except EOFError:
            typer.echo("")
            raise HrcoptError(f"the input ended before the {thing} was complete; session {sid} stays open"
                              + (f" in {db} (resume with --db {db} --session {sid})" if db else "")) from None
        try:
            if line is None:
                typer.echo("\ntime is up: you pass")
                result = study.play_turn(sid, timeout=True)
            elif shown is not None:
                result = study.play_turn(sid, action=line)
            elif line.lower() in ("pass", "p", "w", "-"):
                result = study.play_turn(sid)
            else:
                parts = line.split()
                if len(parts) != 2:
                    typer.echo("type a cube and a slot, e.g. 'blue A', or 'pass'")
                    continue
                result = study.play_turn(sid, parts[0], parts[1])
        except HrcoptError as exc:
            typer.echo(f"not a move: {exc}")
            state = study.state(sid)
            continue
        t = result.turn
        move = t["human_action"] if shown is not None else "pass" if t["human_action"] == "w" else f"{t['cube']} in {t['slot']}"
        typer.echo(f"you: {move}" + ("" if shown is not None else f" ({t['human_action']})"))
        if t["robot_action"] is not None:
            typer.echo("robot is thinking...")
            time.sleep(t["robot_shown_after_s"])
            typer.echo(f"Robot: {t['robot_says']}")
        state = result.state
    typer.echo(f"\n{thing.capitalize()} complete in {len(state['turns'])} turns, task time {state['task_time_s']:g} s.\n")
    store = study.store
    typer.echo(table3_markdown(compare_session(store.session(sid), store.turns(sid))), nl=False)  # it ends its last line


@study_app.command("export")
def export(
    db: Path = typer.Option(..., "--db", help="The study's SQLite file."),
    out: Path = typer.Option(..., "--out", help="Directory to write into (created if needed)."),
    formats: str = typer.Option("csv,parquet", "--format", help="csv, parquet or both (comma-separated)."),
    with_access_keys: bool = typer.Option(False, "--with-access-keys", help="Keep the participants' access keys in participants.*."),
) -> None:
    """Write participants, sessions, puzzles and turns as CSV and Parquet (the database is only
    read: an archived, read-only study exports too)."""
    from hrcopt.study import StudyStore
    from hrcopt.study.export import export_study

    output_folder(out, "--out")
    paths = export_study(StudyStore(existing_db(db), read_only=True), out, tuple(f.strip() for f in formats.split(",") if f.strip()),
                         include_access_keys=with_access_keys)
    for p in paths:
        typer.echo(str(p))


@study_app.command("report")
def report(
    db: Path = typer.Option(..., "--db", help="The study's SQLite file."),
    out: Path = typer.Option(..., "--out", help="Directory to write into (created if needed)."),
    other_case: str | None = typer.Option(None, "--other-case", help="The deduced case (default: C1 for C2/C3 sessions, C2 for C1)."),
    include_training: bool = typer.Option(False, "--include-training", help="Put the training puzzles in Figure 5 too."),
    as_json: bool = typer.Option(False, "--json", help="Print the totals as one JSON document."),
    scenario: list[str] | None = typer.Option(None, "--scenario", help=SCENARIO_HELP),
) -> None:
    """Table 3 per finished session (measured against deduced) and Figure 5 (PNG, SVG, CSV), for
    the puzzles or any task's sessions; the database is only read."""
    from hrcopt.report.study import figure5_rows, session_rows, write_study_report
    from hrcopt.study import StudyStore
    from hrcopt.study.analysis import compare_study, puzzle_times

    output_folder(out, "--out")
    scenario_tasks(scenario)
    comparisons = compare_study(StudyStore(existing_db(db), read_only=True), other_case)
    times = puzzle_times(comparisons, ("training", "study") if include_training else ("study",))
    paths = write_study_report(comparisons, times, out)
    if as_json:
        emit_json({"sessions": session_rows(comparisons), "figure5": figure5_rows(times), "files": [str(p) for p in paths]})
        return
    for c in comparisons:
        typer.echo(f"{c.session_id} {c.puzzle_id:<10} {c.human_actions:<12} measured {c.measured.case} {c.measured.total_time_s:g} s, "
                   f"deduced {c.deduced.case} {c.deduced.total_time_s:g} s")
    for t in times:
        typer.echo(f"{t.puzzle_id:<10} n={t.sessions} measured {t.measured_case} {t.measured_mean_s:.1f} ± {t.measured_std_s:.1f} s, "
                   f"deduced {t.deduced_case} {t.deduced_mean_s:.1f} ± {t.deduced_std_s:.1f} s")
    for p in paths:
        typer.echo(str(p))
