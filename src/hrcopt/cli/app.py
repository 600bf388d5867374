"""The typer application and what every command shares: JSON or table output, the help texts
of options that several commands have, and every mistake reported on one line of stderr with
exit status 2 (no traceback): a usage mistake (unknown option or command, missing option, a
value of the wrong type, an extra argument), bad input to the library, and a file or folder
that cannot be written; and the readers of options that several commands share (numbers, the
study database, the human-model file).

The usage errors come from the click that typer runs on: typer >= 0.29 bundles its own copy
(``typer._click``), older ones use the ``click`` package; :func:`run_app` handles both."""

import copy
import json
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer

from hrcopt.errors import HrcoptError, InvalidGameError

#: Help texts are plain click formatting: typer's rich formatting imports rich (tens of
#: milliseconds at every ``hrcopt --help``) for no information the plain text lacks.
PLAIN_HELP = None

app = typer.Typer(
    name="hrcopt",
    help="Human-robot collaboration decision-making with changeable performance metrics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=PLAIN_HELP,
)

#: One name for the human model's parameters everywhere (Sec. 5.4.1: P(g) = I1, P(w) = I2).
I1_HELP = "I1 = P(human good action g)."
I2_HELP = "I2 = P(human wait w); the error probability is I3 = 1 - I1 - I2."
ITERATION_TIME_HELP = "Scenario file: t of Eq. 12 (scenario.iteration_time), seconds."
UNITS_HELP = "Scenario file: the units to complete (task.units; the puzzle's cubes)."
DURATIONS_HELP = "Scenario file: action durations, agent.action=seconds,... (e.g. robot.g=45,robot.c=45)."
BEHAVIOUR_HELP = ("Scenario file: a human's action probabilities, agent.action=p,... (all of that agent's actions, "
                  "summing to 1; e.g. human.g=0.6,human.w=0.3,human.b=0.1).")
START_HELP = ('Scenario file: play the task from this state, as JSON, e.g. {"done": 1, "tool_ready": true} (a key left '
              "out keeps its initial value; default: the first state).")


class OutputPathError(HrcoptError):
    """A file or folder the command was asked to write cannot be written."""


def _version(value: bool) -> None:
    if value:
        from hrcopt import __version__

        typer.echo(f"hrcopt {__version__}")
        raise typer.Exit(0)


#: What the commands say on stderr besides their errors and warnings, set by the root's
#: ``--quiet`` / ``--verbose``: QUIET nothing more, NORMAL what a run is doing (and progress bars
#: on a terminal), VERBOSE also the details (each stage's time, the command's).
QUIET, NORMAL, VERBOSE = 0, 1, 2
_say = {"level": NORMAL}


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Say nothing on stderr but errors and warnings (no progress)."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Also say each stage's time on stderr."),
) -> None:
    """Human-robot collaboration decision-making with changeable performance metrics
    (Hani Daniel Zakaria et al., Front. Robot. AI 2021)."""
    if quiet and verbose:
        raise HrcoptError("give --quiet or --verbose, not both")
    _say["level"] = QUIET if quiet else VERBOSE if verbose else NORMAL


def info(message: str) -> None:
    """What a run is doing, on stderr (not under ``--quiet``)."""
    if _say["level"] >= NORMAL:
        typer.echo(message, err=True)


def detail(message: str) -> None:
    """A detail of the run, on stderr under ``--verbose`` only."""
    if _say["level"] >= VERBOSE:
        typer.echo(f"hrcopt: {message}", err=True)


def progress(as_json: bool = False) -> bool | None:
    """Whether a progress bar is drawn: never under ``--quiet`` or ``--json`` (a program reads the
    output), else when stderr is a terminal (None: :class:`hrcopt.progress.ProgressBar` looks)."""
    return False if as_json or _say["level"] == QUIET else None


@contextmanager
def stages(names: Sequence[str], title: str, as_json: bool = False) -> Iterator[Callable[[str], None]]:
    """A progress bar over the stages ``names`` of a long run (:func:`progress` says whether it
    is drawn); the callable it gives marks a stage done and, under ``--verbose``, says its time."""
    from hrcopt.progress import ProgressBar

    with ProgressBar(len(names), progress(as_json), title=title) as bar:
        last = time.perf_counter()

        def done(name: str) -> None:
            nonlocal last
            now = time.perf_counter()
            detail(f"{title}: {name} in {now - last:.1f} s")
            last = now
            bar.advance(name)

        yield done


def emit_json(document: Any) -> None:
    """Print one JSON document on stdout."""
    typer.echo(json.dumps(document, indent=2, allow_nan=False))


def study_case(case: str | None) -> str:
    """``--case`` of the puzzle's study and robot: as given, or the paper's study robot's metric set."""
    if case is not None:
        return case
    from hrcopt.tasks.assembly import STUDY_SET

    return STUDY_SET


PROTOCOL_HELP = ("A protocol file (TOML, [protocol]: training, puzzles, drawn, conditions), or 'paper': Sec. 5.3.1's, the two "
                 "training puzzles, then three of the five study puzzles under C2 and under C1, counterbalanced.")


def study_protocol(spec: str, case: str | None):  # noqa: ANN201 - a StudyProtocol
    """``--protocol FILE`` or ``paper`` (:data:`hrcopt.study.protocol.PAPER_PROTOCOL`); with ``--case``, its puzzles under
    that one condition."""
    from hrcopt.study.protocol import PAPER_PROTOCOL, load_protocol

    protocol = PAPER_PROTOCOL if spec == "paper" else load_protocol(spec)
    return protocol if case is None else protocol.under(case)


def fail(message: str) -> None:
    """Report bad input: one line on stderr, exit status 2."""
    typer.echo(f"hrcopt: error: {message}", err=True)
    raise typer.Exit(2)


# -- output paths, checked before any work is done --------------------------------------------
def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _cannot_write(folder: Path) -> str | None:
    """Why nothing can be written in the existing ``folder`` (None: it can). Tried for real with
    a nameless temporary file, so permissions, read-only file systems and the effective user
    are all taken into account."""
    try:
        import tempfile

        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def output_folder(path: str | Path, option: str, whole: bool = True) -> Path:
    """``path`` as a folder the command may create and write into, or one clear error naming
    ``option`` (an existing file, a parent that is a file, a folder that is not writable). A
    folder the command writes ``whole`` (:func:`hrcopt.files.whole_folder`: a new folder beside
    it replaces it) must be new, empty or an earlier run's, and its parent writable."""
    from hrcopt.files import OutputFolderError, check_replaceable

    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{option}: {str(folder)!r} is an existing file; expected a folder (new or existing)")
    if whole:
        try:
            check_replaceable(folder)
        except OutputFolderError as exc:
            raise OutputPathError(f"{option}: {exc}") from None
    existing = _nearest_existing(folder.parent if whole and folder.exists() else folder)
    if not existing.is_dir():
        raise OutputPathError(f"{option}: cannot create the folder {str(folder)!r}: {str(existing)!r} is a file")
    why = _cannot_write(existing)
    if why is not None:
        raise OutputPathError(f"{option}: cannot write into {str(folder)!r}: folder {str(existing)!r}: {why}")
    return folder


def output_file(path: str | Path, option: str) -> Path:
    """``path`` as a file the command may write: its folder must exist and be writable."""
    file = Path(path)
    if file.is_dir():
        raise OutputPathError(f"{option}: {str(file)!r} is a folder; expected a file name")
    parent = file.absolute().parent
    if not parent.is_dir():
        raise OutputPathError(f"{option}: cannot write {str(file)!r}: folder {str(file.parent)!r} does not exist")
    why = _cannot_write(parent)
    if why is not None:
        raise OutputPathError(f"{option}: cannot write {str(file)!r}: folder {str(file.parent)!r}: {why}")
    return file


# -- running the app --------------------------------------------------------------------------
def numbers(text: str, option: str) -> tuple[float, ...]:
    """The comma-separated numbers of ``option`` (at least one)."""
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise InvalidGameError(f"{option} must be comma-separated numbers, got {text!r}") from None
    if not values:
        raise InvalidGameError(f"{option} needs at least one number, got {text!r}")
    return values


def json_object(text: str | None, option: str, example: str) -> dict | None:
    """The JSON object an option gives (None when not given)."""
    from hrcopt.errors import ScenarioError

    if text is None:
        return None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{option}: expected a JSON object, e.g. {example}, got {text!r} ({exc.msg})") from None
    if not isinstance(value, dict):
        raise ScenarioError(f"{option}: expected a JSON object, e.g. {example}, got {text!r}")
    return value


def existing_db(db: Path) -> str:
    """The study database ``--db`` of a command that reads one (it must exist)."""
    if not db.is_file():
        raise HrcoptError(f"no study database at {str(db)!r}; record one with 'hrcopt serve --db FILE' or 'hrcopt play --db FILE'")
    return str(db)


def human_model_file(path: Path | str):  # noqa: ANN201 - a PopulationModel
    """The human model of ``--model FILE`` (the model.json of ``hrcopt study fit``, or a population in TOML)."""
    from hrcopt.humans.population import load_human_model

    return load_human_model(path)


def assembly_model(path: Path | str):  # noqa: ANN201 - a HumanModel
    """The population mean of ``--model FILE`` as the assembly task's (I1, I2)."""
    model = human_model_file(path)
    if model.actions != ("g", "w", "b"):
        raise HrcoptError(f"--model {path}: the assembly task's human plays g, w, b; the model is over {', '.join(model.actions)}")
    from hrcopt.tasks.assembly import HumanModel

    return HumanModel.of(model.behaviour())


def _usage_error_types() -> tuple[type[BaseException], ...]:
    """The ClickException classes of the click copies typer may run on: its own (typer >= 0.29)
    and click itself when it is loaded (an older typer imports it; one that is not loaded
    raised nothing, and importing it would cost every command 15 ms)."""
    found: list[type[BaseException]] = []
    try:  # typer >= 0.29: its own click
        from typer._click.exceptions import ClickException as bundled
    except ImportError:
        bundled = None
    if bundled is not None:
        found.append(bundled)
    click = sys.modules.get("click")
    if click is not None:
        found.append(click.ClickException)
    return tuple(found)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _usage_message(exc: BaseException) -> str:
    """A usage error as one sentence: click's message, the offending value when click's copy in
    typer leaves it out, and where to look for the right usage."""
    format_message = getattr(exc, "format_message", None)
    message = format_message() if callable(format_message) else str(exc)
    errors = getattr(exc.__cause__, "errors", None)  # typer >= 0.29: a pydantic ValidationError
    if callable(errors):
        try:
            inputs = [e.get("input") for e in errors()]
        except Exception:  # noqa: BLE001 - the hint is optional
            inputs = []
        if inputs and isinstance(inputs[0], str | int | float) and repr(inputs[0]) not in message:
            message = f"{message.rstrip('.')} (got {inputs[0]!r})"
    ctx = getattr(exc, "ctx", None)
    path = getattr(ctx, "command_path", None) if ctx is not None else None
    if path:
        message = f"{message.rstrip()} (see '{path} --help')"
    return _one_line(message)


def _params(command: Any) -> list[Any]:
    """A command's options and arguments, and its ``--help`` (made on demand and cached by
    typer 0.29's click)."""
    params = list(getattr(command, "params", ()))
    get_help_option = getattr(command, "get_help_option", None)
    if callable(get_help_option):
        help_option = get_help_option(command.context_class(command))
        if help_option is not None:
            params.append(help_option)
    return params


def _flags_as_flags(command: Any) -> None:
    """typer 0.29's help shows a flag as ``--json <bool>``: a flag takes no value, so it gets an
    empty metavar (older typers already show flags bare)."""
    for param in _params(command):
        if getattr(param, "is_flag", False) and getattr(param, "metavar", None) is None:
            param.metavar = ""
    for sub in getattr(command, "commands", {}).values():
        _flags_as_flags(sub)


_ABBREVIATIONS = ("Eq.", "Eqs.", "Sec.", "Fig.", "e.g.", "i.e.", "vs.")


def _first_sentence(text: str) -> str:
    """The help's first sentence, whole, where a period after Eq., Sec., e.g. ... does not end it."""
    words = " ".join(text.split()).split(" ")
    out: list[str] = []
    for word in words:
        out.append(word)
        if word.endswith(".") and not word.endswith(_ABBREVIATIONS):
            break
    return " ".join(out)


def _short_helps(command: Any) -> None:
    """The command list shows each command's first sentence whole (click cuts at "Eq.")."""
    for sub in getattr(command, "commands", {}).values():
        if getattr(sub, "short_help", None) is None and getattr(sub, "help", None):
            sub.short_help = _first_sentence(sub.help)
        _short_helps(sub)


def _plain(annotation: Any, value: Any) -> Any:
    """A command-line value as ``annotation`` (str, int, float, bool or Path), read as typer's
    pydantic adapters read it (an int may be written 5.0; surrounding spaces are ignored);
    ValueError if it is not one."""
    if annotation is str or isinstance(value, annotation):
        return value if isinstance(value, annotation) else str(value)
    text = str(value).strip()
    if annotation is int:
        whole, _, zeros = text.partition(".")
        if zeros.strip("0"):
            raise ValueError(f"{value!r} is not a valid integer")
        try:
            return int(whole)
        except ValueError:
            raise ValueError(f"{value!r} is not a valid integer") from None
    if annotation is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"{value!r} is not a valid number") from None
    if annotation is bool:
        if text.lower() in ("", "0", "false", "f", "no", "n", "off"):
            return False
        if text.lower() in ("1", "true", "t", "yes", "y", "on"):
            return True
        raise ValueError(f"{value!r} is not a valid boolean")
    return Path(text)


#: The annotations :func:`_plain` reads (a list of one of them: an option given several times).
PLAIN_TYPES = (str, int, float, bool, Path)


def _plain_values(command: Any) -> None:
    """typer >= 0.29 reads every option's value through a pydantic adapter that it builds when
    the command runs, for every option given or not, importing pydantic first: 100-160 ms of
    every command's start for options that are plain strings, numbers, flags and paths. Those
    options read their values with :func:`_plain` instead (typer's own reading of a path's
    checks, and of every other option, unchanged); an older typer reads them through click."""
    try:
        from dataclasses import dataclass, fields

        from typer._click.exceptions import BadParameter
        from typer._coercion import RuntimeParam
        from typer._param_types import coerce_cli_path
    except ImportError:  # typer < 0.29: click's types, no pydantic
        return
    if {f.name for f in fields(RuntimeParam)} != {"parameter_info", "annotation"}:  # another typer: its own reading
        return

    @dataclass(frozen=True)
    class Plain(RuntimeParam):
        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            many = isinstance(value, (list, tuple))
            kind = self.annotation.__args__[0] if many else self.annotation
            try:
                out = [_plain(kind, v) for v in value] if many else _plain(kind, value)
            except ValueError as exc:
                raise BadParameter(f"{exc}.", ctx=ctx, param=param) from None
            if kind is Path:
                return coerce_cli_path(out, self.parameter_info, path_type=Path, param=param, ctx=ctx)
            return out

    def plain(info: Any, annotation: Any) -> bool:
        if getattr(annotation, "__origin__", None) is list:
            annotation = annotation.__args__[0]
        return (annotation in PLAIN_TYPES and info.parser is None and getattr(info, "click_type", None) is None and info.min is None
                and info.max is None and (annotation is Path or not getattr(info, "path_type", None)))

    def walk(cmd: Any) -> None:
        for param in _params(cmd):
            descriptor = getattr(param, "type_descriptor", None)
            if (descriptor is not None and getattr(param, "_runtime_param", False) is None and not descriptor.is_file
                    and not descriptor.is_choice and plain(descriptor.parameter_info, descriptor.annotation)):
                param._runtime_param = Plain(parameter_info=descriptor.parameter_info, annotation=descriptor.annotation)
        for sub in getattr(cmd, "commands", {}).values():
            walk(sub)

    walk(command)


def command_name(argv: Sequence[str]) -> str | None:
    """The command a run of ``hrcopt argv`` names: its first argument that is not a root option
    (they take no value); None when there is none (``hrcopt --help``)."""
    return next((a for a in argv if not a.startswith("-")), None)


def _registered_name(info: Any) -> str:
    return info.name or info.callback.__name__.lower().replace("_", "-")


def cli_command(name: str | None = None) -> Any:
    """The click command of the app (what ``hrcopt`` runs): with ``name``, a registered command
    or group, the root with that command alone (the run of one command does not build the
    others'), else with every command registered."""
    only = app
    if name is not None:
        commands = [c for c in app.registered_commands if _registered_name(c) == name]
        groups = [g for g in app.registered_groups if g.name == name]
        if commands or groups:
            only = copy.copy(app)
            only.registered_commands, only.registered_groups = commands, groups
    command = typer.main.get_command(only)
    _flags_as_flags(command)
    _short_helps(command)
    _plain_values(command)
    return command


#: The exit status of a run stopped by Ctrl-C (128 + SIGINT, as a shell reports it).
INTERRUPTED = 130


def run_app(argv: list[str] | None = None) -> int:
    """Run the app with ``argv``; every mistake becomes one stderr line and exit status 2, and
    Ctrl-C the line "hrcopt: interrupted" and exit status 130 (no traceback)."""
    usage_errors = _usage_error_types()
    _say["level"] = NORMAL
    started = time.perf_counter()
    try:
        # Without standalone mode click returns the code of a typer.Exit raised in a command
        # (typer >= 0.29 turns Ctrl-C into Exit(130); older ones raise Abort).
        code = cli_command(command_name(sys.argv[1:] if argv is None else argv)).main(args=argv, prog_name="hrcopt", standalone_mode=False)
    except HrcoptError as exc:
        typer.echo(f"hrcopt: error: {_one_line(exc)}", err=True)
        return 2
    except typer.Exit as exc:
        code = int(exc.exit_code or 0)
    except (typer.Abort, KeyboardInterrupt):
        code = INTERRUPTED
    except usage_errors as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # a group without its command: the help is the answer
            text = exc.format_message()
            if text.strip():
                typer.echo(text)
            return 0
        typer.echo(f"hrcopt: error: {_usage_message(exc)}", err=True)
        return 2
    except OSError as exc:
        # A file or folder that could not be written or read after the checks passed: which
        # one and why, in one line (files are written through a temporary file and a rename,
        # so nothing half-written is left behind).
        where = f"{exc.filename}: " if exc.filename else ""
        typer.echo(f"hrcopt: error: {where}{exc.strerror or exc}", err=True)
        return 2
    if code == INTERRUPTED:
        typer.echo("hrcopt: interrupted", err=True)
        return INTERRUPTED
    detail(f"done in {time.perf_counter() - started:.1f} s")
    return code if isinstance(code, int) else 0
