"""The command line's handling of mistakes, in-process against the installed typer/click: every
usage mistake, bad value and unwritable output path is one line on stderr, exit status 2, no
traceback and nothing written; help shows flags as flags; `serve` on a port in use says so
before printing its addresses and token; --quiet and --verbose say less or more on stderr, a
long run shows its progress on a terminal, and Ctrl-C is one line and exit status 130."""

from __future__ import annotations

import os
import re
import signal
import socket

import pytest

from hrcopt.cli.app import I1_HELP, I2_HELP, cli_command, command_name
from hrcopt.cli.main import load_commands, run_app
from hrcopt.study import StudyStore
from tests.conftest import cli_process

load_commands([])  # every command registered, as `hrcopt --help` has them


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, out: str, err: str, *mentions: str) -> str:
    assert code == 2, (code, out, err)
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hrcopt: error: "), err
    assert "Traceback" not in err and out == "", (out, err)
    for m in mentions:
        assert m in lines[0], (m, lines[0])
    return lines[0]


# -- usage mistakes -----------------------------------------------------------------------------
USAGE_MISTAKES = [
    (["simulate", "--cube", "4"], ["--cube", "--cubes", "hrcopt simulate --help"]),             # unknown option
    (["decide", "--human-action", "g", "--colour", "red"], ["--colour"]),                        # unknown option
    (["simulat"], ["simulat", "simulate"]),                                                      # unknown command
    (["study", "exprot", "--db", "x"], ["exprot"]),                                              # unknown subcommand
    (["decide", "--case", "C2"], ["--human-action"]),                                            # missing option
    (["study", "export", "--db", "x.sqlite"], ["--out"]),                                        # missing option
    (["simulate", "--ratio", "five"], ["--ratio", "five"]),                                      # wrong type (number)
    (["simulate", "--cubes", "4.5"], ["--cubes", "4.5"]),                                        # wrong type (integer)
    (["decide", "--human-action", "g", "--i1", "most"], ["--i1", "most"]),                       # wrong type (optional)
    (["decide", "--human-action", "g", "--json", "true"], ["true"]),                             # extra argument
    (["scenarios", "extra"], ["extra"]),                                                         # extra argument
    (["simulate", "--cubes"], ["--cubes"]),                                                      # option without its value
]


@pytest.mark.parametrize("argv, mentions", USAGE_MISTAKES, ids=[" ".join(argv) for argv, _ in USAGE_MISTAKES])
def test_usage_mistakes_are_one_line_and_exit_2(capsys, argv, mentions):
    assert_one_line_error(*run(capsys, *argv), *mentions)


def test_bad_values_for_the_library_are_one_line_and_exit_2(capsys):
    line = assert_one_line_error(*run(capsys, "decide", "--human-action", "q"))
    assert "'q'" in line
    assert_one_line_error(*run(capsys, "simulate", "--cubes", "0", "--exact"), "cubes")
    assert_one_line_error(*run(capsys, "decide", "--human-action", "g", "--case", "C3"), "--i1", "--i2")


# -- output paths -------------------------------------------------------------------------------
def test_output_into_a_missing_folder(capsys, tmp_path):
    target = tmp_path / "missing" / "dir" / "x.efg"
    assert_one_line_error(*run(capsys, "export-efg", "assembly_c1", "-o", str(target)), "--output", str(target), "does not exist")
    assert not (tmp_path / "missing").exists()


def test_an_existing_file_where_a_folder_is_expected(capsys, tmp_path):
    existing = tmp_path / "results.txt"
    existing.write_text("keep me\n")
    for argv in (["reproduce", "--out", str(existing), "--games", "10"],
                 ["compare", "--out", str(existing), "--no-adaptive", "--cubes", "2", "--ratios", "1"],
                 ["gutter", "train", "--out", str(existing)]):
        assert_one_line_error(*run(capsys, *argv), "--out", str(existing), "existing file")
    # a folder below an existing file cannot be created
    assert_one_line_error(*run(capsys, "reproduce", "--out", str(existing / "sub")), "--out", "is a file")
    assert existing.read_text() == "keep me\n"
    # a folder where a file is expected
    assert_one_line_error(*run(capsys, "export-efg", "assembly_c1", "-o", str(tmp_path)), "--output", "is a folder")


def test_output_into_a_read_only_folder(capsys, tmp_path, make_read_only):
    db = tmp_path / "study.sqlite"
    StudyStore(db).close()  # an (empty) study to export
    (tmp_path / "archive").mkdir()
    read_only_folder = make_read_only(tmp_path / "archive")
    for argv in (["export-efg", "assembly_c1", "-o", str(read_only_folder / "x.efg")],
                 ["reproduce", "--out", str(read_only_folder / "results"), "--games", "10"],
                 ["study", "export", "--db", str(db), "--out", str(read_only_folder / "export")]):
        line = assert_one_line_error(*run(capsys, *argv), str(read_only_folder))
        assert "Permission denied" in line or "Operation not permitted" in line or "Read-only" in line, line
    assert list(read_only_folder.iterdir()) == []


@pytest.mark.slow
def test_a_command_asked_for_json_only_writes_no_file(capsys, tmp_path, monkeypatch):
    """``--json`` without ``--out`` prints the document and writes nothing (study fit wrote a fit/
    folder into the current one, compare a compare/ folder, gutter train a gutter_out/ one)."""
    import json

    monkeypatch.chdir(tmp_path)
    (tmp_path / "population.toml").write_text('[population]\nactions = ["g", "w", "b"]\nmean = { g = 0.6, w = 0.2, b = 0.2 }\n'
                                              'concentration = 8\n')
    assert run_app(["study", "simulate", "--population", "population.toml", "--participants", "3", "--db", "study.sqlite"]) == 0
    capsys.readouterr()
    def written() -> list[str]:  # beside the inputs (SQLite's -wal/-shm files come and go with its connections)
        return sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("study.sqlite"))

    for argv in (["study", "fit", "--db", "study.sqlite", "--bootstrap", "0"],
                 ["compare", "--cubes", "2", "--ratios", "1", "--pass-times", "0", "--no-adaptive"],
                 ["gutter", "train", "--method", "value-iteration"]):
        code, out, err = run(capsys, *argv, "--json")
        assert code == 0, err
        assert json.loads(out)["files"] == [] and written() == ["population.toml"], argv


def test_a_results_folder_of_the_users_own_files_is_refused_before_any_work(capsys, tmp_path):
    """A results folder is replaced as a whole: a folder that holds other files is refused at once,
    one line naming the option and the folder, and left as it was."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    for argv in (["reproduce", "--out", str(mine)], ["compare", "--out", str(mine)],
                 ["study", "export", "--db", str(tmp_path / "none.sqlite"), "--out", str(mine)]):
        assert_one_line_error(*run(capsys, *argv), "--out", "mine' holds files that hrcopt did not write as one folder")
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


def test_a_file_written_by_a_command_is_complete(capsys, tmp_path):
    target = tmp_path / "c1.efg"
    code, out, err = run(capsys, "export-efg", "assembly_c1", "-o", str(target))
    assert code == 0, err
    assert target.read_text().startswith("EFG 2 R") and [p.name for p in tmp_path.iterdir()] == ["c1.efg"]


# -- help -----------------------------------------------------------------------------------------
def commands(command, path=("hrcopt",)):
    yield path, command
    for name, sub in getattr(command, "commands", {}).items():
        yield from commands(sub, (*path, name))


def test_help_shows_flags_as_flags_on_every_command(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    seen_flags = 0
    for path, command in commands(cli_command()):
        code, out, err = run(capsys, *path[1:], "--help")
        assert code == 0 and err == "", (path, err)
        assert "<bool>" not in out, (path, out)
        flags = [p for p in command.params if getattr(p, "is_flag", False)]
        seen_flags += len(flags)
        for p in flags:
            line = next(line for line in out.splitlines() if p.opts[0] in line)
            assert "<" not in line.split(p.opts[0], 1)[1].split("  ")[0], (path, line)
    assert seen_flags >= 10  # --json, --exact, --figures/--no-figures, ... are flags


def test_the_command_lists_show_each_first_sentence_whole(capsys, monkeypatch):
    """A group's --help lists its commands with their help's first sentence, whole: neither cut
    at "Eq." nor shortened with "..."."""
    monkeypatch.setenv("COLUMNS", "400")
    groups = [(path, c) for path, c in commands(cli_command()) if getattr(c, "commands", None)]
    assert len(groups) >= 4  # hrcopt, study, board, robot, gutter
    for path, group in groups:
        code, out, _ = run(capsys, *path[1:], "--help")
        listing = " ".join(out.split("Commands:", 1)[1].split())
        for name, sub in group.commands.items():
            first = " ".join(sub.help.split()).split(". ")[0]
            assert first.split(" (Eq.")[0] in listing, (path, name)
        assert "..." not in listing, path


def test_a_run_builds_the_command_it_names_alone():
    """``hrcopt simulate ...`` builds the simulate command only; a group keeps every command of
    its own; a name no command has, or none, builds them all (the help, the suggestion)."""
    load_commands([])
    every = cli_command()
    assert len(every.commands) >= 20 and command_name(["-q", "study", "fit", "--db", "x"]) == "study"
    assert list(cli_command("simulate").commands) == ["simulate"] and list(cli_command("export-efg").commands) == ["export-efg"]
    study = cli_command("study").commands
    assert list(study) == ["study"] and list(study["study"].commands) == list(every.commands["study"].commands)
    assert list(cli_command("simulat").commands) == list(cli_command(None).commands) == list(every.commands)


def test_i1_and_i2_have_one_name_everywhere():
    found = []
    for path, command in commands(cli_command()):
        for p in getattr(command, "params", ()):
            if "--i2" in p.opts:
                assert p.help.startswith(I2_HELP), (path, p.help)
                found.append(path)
            if "--i1" in p.opts:
                assert p.help.startswith(I1_HELP), (path, p.help)
    assert len(found) >= 6 and "wait" in I2_HELP and "pass" not in I2_HELP


# -- serve ----------------------------------------------------------------------------------------
def test_serve_on_a_port_in_use_says_so_before_printing_addresses(capsys, tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        db = tmp_path / "study.sqlite"
        line = assert_one_line_error(*run(capsys, "serve", "--port", str(port), "--db", str(db), "--token", "x" * 20),
                                     f"--port {port}", "in use")
    assert "token" not in line and "http://" not in line
    assert not db.exists()  # nothing created either


# -- what a run says on stderr: --quiet, --verbose, Ctrl-C ---------------------------------------
def test_quiet_and_verbose_are_global_options(capsys):
    code, out, err = run(capsys, "--quiet", "--verbose", "decide", "--human-action", "g")
    assert_one_line_error(code, out, err, "--quiet", "--verbose")
    code, out, err = run(capsys, "decide", "--human-action", "g")
    assert code == 0 and err == "" and "robot g" in out
    code, out_verbose, err = run(capsys, "-v", "decide", "--human-action", "g")
    assert code == 0 and out_verbose == out  # the output is the same; the details go to stderr
    assert re.fullmatch(r"hrcopt: done in \d+\.\d s\n", err), err
    code, out_quiet, err = run(capsys, "-q", "decide", "--human-action", "g")
    assert code == 0 and out_quiet == out and err == ""


def test_quiet_silences_what_a_run_is_doing_but_not_its_errors(capsys, tmp_path):
    argv = ("compare", "--cubes", "2", "--ratios", "1", "--pass-times", "0", "--no-figures", "--no-adaptive", "--correction", "immediate")
    code, out, err = run(capsys, *argv, "--out", str(tmp_path / "a"))
    assert code == 0 and err == "exact comparison done (immediate corrections)\n", err
    code, out_quiet, err = run(capsys, "--quiet", *argv, "--out", str(tmp_path / "b"))
    assert code == 0 and err == "" and out_quiet == out.replace(str(tmp_path / "a"), str(tmp_path / "b"))
    (tmp_path / "file").write_text("")
    code, out, err = run(capsys, "--quiet", *argv, "--out", str(tmp_path / "file" / "c"))
    assert_one_line_error(code, out, err, "--out")


@pytest.mark.slow
def test_ctrl_c_is_one_line_and_exit_130(tmp_path):
    from tests.cli.test_fitting import POPULATION

    (tmp_path / "population.toml").write_text(POPULATION)
    assert run_app(["study", "simulate", "--population", str(tmp_path / "population.toml"), "--participants", "6",
                    "--db", str(tmp_path / "study.sqlite"), "--seed", "2"]) == 0
    proc = cli_process("-v", "study", "fit", "--db", str(tmp_path / "study.sqlite"), "--out", str(tmp_path / "fit"),
                       "--bootstrap", "2000")
    first = proc.stderr.readline()  # the fit is under way: its first stage is done
    assert first.startswith("hrcopt: fitting: population in"), first
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, err)
    assert "Traceback" not in err and err.splitlines()[-1] == "hrcopt: interrupted", err
    assert not (tmp_path / "fit" / "model.json").exists()


def on_a_terminal(*argv: str) -> tuple[int, str]:
    """Run ``hrcopt ARGV`` with stderr a terminal (a pseudo-terminal): its exit status and what
    the terminal received."""
    import pty

    main, child = pty.openpty()
    proc = cli_process(*argv, stderr=child, env={**os.environ, "COLUMNS": "120", "TERM": "xterm"})
    os.close(child)
    received = b""
    while True:
        try:
            chunk = os.read(main, 65536)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        received += chunk
    os.close(main)
    proc.communicate(timeout=300)
    return proc.returncode, received.decode(errors="replace")


@pytest.mark.slow
def test_study_fit_shows_its_progress_on_a_terminal_unless_quiet(tmp_path):
    from tests.cli.test_fitting import POPULATION

    (tmp_path / "population.toml").write_text(POPULATION)
    assert run_app(["study", "simulate", "--population", str(tmp_path / "population.toml"), "--participants", "6",
                    "--db", str(tmp_path / "study.sqlite"), "--seed", "2"]) == 0
    fit = ("study", "fit", "--db", str(tmp_path / "study.sqlite"), "--bootstrap", "100", "--no-figures")
    code, shown = on_a_terminal(*fit, "--out", str(tmp_path / "a"))
    assert code == 0, shown
    assert "fitting" in shown and re.search(r"[1-7]/7", shown), shown  # the bar over the fit's 7 stages
    code, shown = on_a_terminal("--quiet", *fit, "--out", str(tmp_path / "b"))
    assert code == 0 and "fitting" not in shown and "/7" not in shown, shown
    code, out, err = run_cli(*fit, "--out", str(tmp_path / "c"))  # stderr not a terminal: no bar
    assert code == 0 and "fitting" not in err and "/7" not in err, err


def run_cli(*argv: str) -> tuple[int, str, str]:
    proc = cli_process(*argv)
    out, err = proc.communicate(timeout=300)
    return proc.returncode, out, err


@pytest.mark.slow
def test_the_sweep_shows_its_progress_on_a_terminal_unless_quiet_or_json():
    simulate = ("simulate", "--cubes", "4", "--ratio", "3", "--games", "100000")
    code, shown = on_a_terminal(*simulate)
    assert code == 0 and "simulating" in shown, shown
    code, shown = on_a_terminal("--quiet", *simulate)
    assert code == 0 and "simulating" not in shown, shown
    code, shown = on_a_terminal(*simulate, "--json")
    assert code == 0 and "simulating" not in shown, shown
