"""Every code block of README.md and docs/*.md runs, pasted as is, the way a reader would run
it: one fresh folder and one Python session per document, the blocks in order.

* ``python``: executed in the document's Python session; a ``text`` block right after it is
  its printed output, compared exactly.
* ``bash`` / ``sh``: run by ``bash -euo pipefail`` in the document's folder (``hrcopt`` is the
  installed console script of the interpreter running the tests).
* ``console``: each ``$ command`` is run, and the lines after it are its output (stdout and
  stderr, as a terminal shows them), compared exactly; ``...`` in a line stands for any text
  (a session id, a wall-clock time), and a line ``...`` alone for any lines.

A command is shown in a fenced block only, and its output in a ``console`` block only (a
``bash`` block's comment line would be an output that no test compares); no output is pasted
into a paragraph (the fast checks below).
* ``toml``: parsed; with ``write FILE`` / ``append FILE`` it becomes (part of) a file.

An HTML comment right before a block says how to run it, in lines of its own::

    <!-- doc-test
    write kitting.toml                 the block is the file kitting.toml
    shell: sed -i 's/a/b/' kitting.toml a command run before the block (as the reader's edit)
    stdin: blue A                      a line the command reads (repeatable)
    requires: pygambit                 skip, saying so, unless the module imports
    not run: REASON                    never run (a server that runs forever...): REASON is said
    -->

A block that is not run is a skipped test carrying its reason (``pytest -rs`` lists them).
Running the documents takes minutes (whole reproductions, a study played in a terminal...), so
it is a slow test; the checks of the blocks' form are fast.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN = ("python", "bash", "sh", "console", "toml")
FENCE = re.compile(r"^```(\w*)[^\n]*$")
TIMEOUT_S = 600


@dataclass
class Block:
    document: Path
    line: int
    language: str
    code: str
    directives: dict = field(default_factory=dict)
    output: str | None = None  # the text block right after a python block

    @property
    def where(self) -> str:
        return f"{self.document.relative_to(ROOT)}:{self.line}"


def _directives(comment: list[str]) -> dict:
    found: dict = {"shell": [], "stdin": []}
    for raw in comment:
        line = raw.strip()
        if not line or line in ("<!-- doc-test", "-->"):
            continue
        key, sep, value = line.partition(":")
        if sep and key in ("shell", "stdin"):
            found[key].append(value.strip())
        elif sep and key in ("not run", "requires"):
            found[key] = value.strip()
        elif line.split()[0] in ("write", "append") and len(line.split()) == 2:
            found[line.split()[0]] = line.split()[1]
        else:
            raise AssertionError(f"unknown doc-test directive {line!r}")
    return found


def blocks_of(document: Path) -> list[Block]:
    lines = document.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    k = 0
    last_kind: str | None = None
    while k < len(lines):
        match = FENCE.match(lines[k])
        if not match:
            if lines[k].strip():
                last_kind = None
            k += 1
            continue
        language, start = match.group(1), k
        end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
        code = "\n".join(lines[k + 1:end]) + "\n"
        comment: list[str] = []
        j = start - 1
        if j >= 0 and lines[j].strip() == "-->":
            while j >= 0 and not lines[j].startswith("<!-- doc-test"):
                j -= 1
            comment = lines[j:start]
        if language == "text" and last_kind == "python" and blocks and blocks[-1].output is None:
            blocks[-1].output = code
        elif language in RUN:
            blocks.append(Block(document, start + 1, language, code, _directives(comment)))
        last_kind = language if language in RUN or language == "text" else None
        k = end + 1
    return blocks


def _environment() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    env.setdefault("PYTHONPATH", str(ROOT / "src"))
    return env


def _shell(command: str, folder: Path, stdin: list[str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-euo", "pipefail", "-c", command], cwd=folder, env=_environment(), text=True,
                          input="".join(f"{line}\n" for line in stdin or []), capture_output=True, timeout=TIMEOUT_S)


def _run_console(block: Block, folder: Path) -> None:
    steps: list[tuple[str, list[str]]] = []
    for line in block.code.splitlines():
        if line.startswith("$ "):
            steps.append((line[2:], []))
        elif steps:
            steps[-1][1].append(line)
        else:
            raise AssertionError(f"{block.where}: a console block starts with '$ command'")
    for command, expected in steps:
        result = _shell(command, folder, block.directives["stdin"])
        shown = "".join(line.rstrip() + "\n" for line in (result.stdout + result.stderr).splitlines())
        assert output_pattern(expected).fullmatch(shown), f"{block.where}: $ {command}\n{result.stdout}{result.stderr}"


def output_pattern(expected: list[str]) -> re.Pattern:
    """The lines a console block shows, as a pattern of the whole output (each line ending in a
    newline): exact, except ``...`` (any text within a line; a line of its own: any lines, or none)."""
    parts = []
    for line in (line.rstrip() for line in expected):
        if line == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            parts.append("[^\n]*?".join(re.escape(piece) for piece in line.split("...")) + "\n")
    return re.compile("".join(parts))


def _run_python(block: Block, session: dict, folder: Path) -> None:
    out = io.StringIO()
    with contextlib.chdir(folder), contextlib.redirect_stdout(out):
        exec(compile(block.code, block.where, "exec"), session)  # noqa: S102 - the documentation's own code
    if block.output is not None:
        assert out.getvalue().rstrip() == block.output.rstrip(), f"{block.where}: printed\n{out.getvalue()}"


def run_block(block: Block, session: dict, folder: Path) -> None:
    d = block.directives
    for command in d["shell"]:
        setup = _shell(command, folder)
        assert setup.returncode == 0, f"{block.where}: setup {command!r} failed: {setup.stderr}"
    if block.language == "toml":
        tomllib.loads(block.code)
        if "write" in d:
            (folder / d["write"]).write_text(block.code, encoding="utf-8")
        if "append" in d:
            with (folder / d["append"]).open("a", encoding="utf-8") as fh:
                fh.write("\n" + block.code)
    elif block.language == "python":
        _run_python(block, session, folder)
    elif block.language == "console":
        _run_console(block, folder)
    else:
        result = _shell(block.code, folder, d["stdin"])
        assert result.returncode == 0, f"{block.where} exited {result.returncode}:\n{result.stdout}\n{result.stderr}"


def _runnable(block: Block) -> bool:
    required = block.directives.get("requires")
    return "not run" not in block.directives and (required is None or importlib.util.find_spec(required) is not None)


def run_document(document: Path, folder: Path) -> int:
    session: dict = {"__name__": "__main__"}
    ran = 0
    for block in blocks_of(document):
        if not _runnable(block):
            continue
        run_block(block, session, folder)
        ran += 1
    return ran


ALL_BLOCKS = [b for doc in DOCUMENTS for b in blocks_of(doc)]


@pytest.mark.slow
@pytest.mark.parametrize("document", [d for d in DOCUMENTS if any(_runnable(b) for b in blocks_of(d))],
                         ids=lambda d: str(d.relative_to(ROOT)))
def test_the_document_runs_as_written(document, tmp_path):
    run_document(document, tmp_path)


@pytest.mark.parametrize("block", [b for b in ALL_BLOCKS if not _runnable(b)], ids=lambda b: b.where)
def test_a_block_that_is_not_run_says_why(block):
    reason = block.directives.get("not run") or f"needs the {block.directives['requires']} module, not installed here"
    assert len(reason) > 20, f"{block.where}: say why the block cannot run"
    pytest.skip(f"{block.where}: {reason}")


def test_every_code_block_is_of_a_kind_that_runs():
    """A block of another language is output or a synopsis: it is marked ``text``."""
    for document in DOCUMENTS:
        lines = document.read_text(encoding="utf-8").splitlines()
        inside = False
        for k, line in enumerate(lines, start=1):
            if line.startswith("```"):
                if not inside:
                    language = line[3:].strip()
                    assert language in (*RUN, "text"), f"{document.relative_to(ROOT)}:{k}: a block of language {language!r}"
                inside = not inside


# -- the blocks' form (fast) ----------------------------------------------------------------------
SHOWN_COMMAND = re.compile(r"^    (\$ |hrcopt |python |curl )")


def _prose(document: Path) -> list[tuple[int, str]]:
    """The lines outside fenced blocks and HTML comments, numbered from 1."""
    out, fenced, comment = [], False, False
    for k, line in enumerate(document.read_text(encoding="utf-8").splitlines(), start=1):
        if line.startswith("```"):
            fenced = not fenced
        elif line.startswith("<!--"):
            comment = "-->" not in line
        elif comment:
            comment = "-->" not in line
        elif not fenced:
            out.append((k, line))
    return out


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda d: str(d.relative_to(ROOT)))
def test_a_command_is_shown_in_a_fenced_block_that_the_test_runs(document):
    """An indented block is never run: a command shown so could be wrong for ever."""
    shown = [f"{document.name}:{k}: {line.strip()}" for k, line in _prose(document) if SHOWN_COMMAND.match(line)]
    assert not shown, "show these commands in a fenced console (or bash) block:\n" + "\n".join(shown)


@pytest.mark.parametrize("block", [b for b in ALL_BLOCKS if b.language in ("bash", "sh") and _runnable(b)], ids=lambda b: b.where)
def test_a_shell_block_shows_no_output_in_comments(block):
    """A ``bash`` block's output is not compared: what a command prints is shown in a console block."""
    comments = [line for line in block.code.splitlines() if line.strip().startswith("#")]
    assert not comments, f"{block.where}: show the output in a console block ($ command, then its lines): {comments[0]!r}"


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda d: str(d.relative_to(ROOT)))
def test_no_printed_output_is_pasted_into_a_paragraph(document):
    """A line of a block's output (console, or a Python block's printed text) in the prose, not
    quoted between backticks, is a paste gone wrong (a command's output inside two sentences)."""
    printed = {line.strip() for b in blocks_of(document) for line in
               ([ln for ln in b.code.splitlines() if not ln.startswith("$ ")] if b.language == "console" else
                (b.output or "").splitlines()) if len(line.strip()) >= 25 and line.strip() != "..."}
    quoted = re.compile(r"`[^`]*`")  # an output quoted in the prose, between backticks, is fine
    pasted = [f"{document.name}:{k}: {line.strip()}" for k, line in _prose(document)
              if any(p in quoted.sub("", line) for p in printed)]
    assert not pasted, "output lines in the prose:\n" + "\n".join(pasted)
