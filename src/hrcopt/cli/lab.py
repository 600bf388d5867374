"""``hrcopt lab scene``: the simulated lab (:mod:`hrcopt.lab`). MuJoCo is imported inside the
commands, so that ``hrcopt --help`` stays fast."""

from pathlib import Path

import typer

from hrcopt.cli.app import PLAIN_HELP, app, output_folder
from hrcopt.cli.robot import PUZZLES_HELP, _layout

lab_app = typer.Typer(help="The simulated lab: the paper's experiment in MuJoCo (the scene, its cameras).", no_args_is_help=True,
                      rich_markup_mode=PLAIN_HELP)
app.add_typer(lab_app, name="lab")


@lab_app.command("scene")
def lab_scene(
    puzzle: str = typer.Argument(..., help="The puzzle id, e.g. puzzle-2."),
    out: Path = typer.Option(..., "--out", help="The folder to write scene.xml, its textures and each camera's calibration file into."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Write the puzzle's scene (table, printed board, cubes, the robot's and an overhead camera) in MJCF, with each camera's
    calibration file (for hrcopt robot run --camera mujoco:SCENE.xml --calibration DIR/robot.calibration.json)."""
    from hrcopt.lab.scene import write_scene

    layout, _ = _layout(puzzle, puzzles)
    typer.echo(str(write_scene(layout, output_folder(out, "--out"))))
