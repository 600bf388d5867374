"""The typer application and what every command shares: JSON or table output, and bad input
reported on one line of stderr with exit status 2 (no traceback)."""

from __future__ import annotations

import json
import sys
from typing import Any

import typer

from hrcopt.errors import HrcoptError

app = typer.Typer(
    name="hrcopt",
    help="Human-robot collaboration decision-making with changeable performance metrics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        from hrcopt import __version__

        typer.echo(f"hrcopt {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """Human-robot collaboration decision-making with changeable performance metrics
    (Hani Daniel Zakaria et al., Front. Robot. AI 2021)."""


def emit_json(document: Any) -> None:
    """Print one JSON document on stdout."""
    typer.echo(json.dumps(document, indent=2, allow_nan=False))


def fail(message: str) -> None:
    """Report bad input: one line on stderr, exit status 2."""
    typer.echo(f"hrcopt: error: {message}", err=True)
    raise typer.Exit(2)


def run_app(argv: list[str] | None = None) -> int:
    """Run the app; our own errors become one stderr line and exit status 2."""
    try:
        # Without standalone mode click returns the code of a typer.Exit raised in a command.
        code = app(args=argv, standalone_mode=False)
    except HrcoptError as exc:
        typer.echo(f"hrcopt: error: {exc}", err=True)
        return 2
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except (typer.Abort, KeyboardInterrupt):
        typer.echo("hrcopt: interrupted", err=True)
        return 130
    except Exception as exc:  # click usage errors carry their own exit code
        import click

        if isinstance(exc, click.ClickException):
            exc.show(file=sys.stderr)
            return exc.exit_code
        raise
    return code if isinstance(code, int) else 0
