"""``hrcopt lab scene``, ``hrcopt lab view``, ``hrcopt lab run`` and ``hrcopt lab ros``: the simulated lab (:mod:`hrcopt.lab`). MuJoCo is imported inside the
commands, so that ``hrcopt --help`` stays fast."""

import sys
from pathlib import Path

import typer

from hrcopt.cli.app import PLAIN_HELP, PROTOCOL_HELP, app, output_file, output_folder, study_protocol
from hrcopt.cli.robot import PUZZLES_HELP, _layout
from hrcopt.errors import HrcoptError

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


@lab_app.command("view")
def lab_view(
    scene: Path = typer.Argument(..., help="A scene.xml written by hrcopt lab scene."),
    out: Path = typer.Option(..., "--out", help="The PNG to write: the scene as the camera sees it."),
    camera: str = typer.Option("robot", "--camera", help="The scene's camera: robot or overhead."),
    board: str = typer.Option("", "--board", help="Cubes to set in slots first, CUBE:SLOT,... e.g. orange:B (default: the empty "
                                                  "board, every cube in front of it)."),
    hand: str = typer.Option("", "--hand", help="CUBE:SLOT: the participant's hand holds the cube over the slot, hesitating "
                                                "30 mm above it."),
    arm: str = typer.Option("", "--arm", help="CUBE:SLOT: the robot's arm carries the cube over the slot."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Render what a camera of the scene sees, and say what the perceiver makes of it with the camera's calibration file (does
    the camera see the board from where it stands; what does a hand or the arm over it hide?)."""
    import cv2

    from hrcopt.files import atomic_write
    from hrcopt.lab.participant import hold_over
    from hrcopt.lab.robot import carry_over
    from hrcopt.lab.scene import scene_puzzle
    from hrcopt.lab.simulation import LabSimulation
    from hrcopt.robot.perception import CameraCalibration, Perceiver

    def pair(text: str, option: str) -> tuple[str, str]:
        cube, sep, slot = text.strip().partition(":")
        if not sep or cube not in {c.name for c in layout.puzzle.cubes} or slot not in layout.slots:
            raise HrcoptError(f"{option} takes CUBE:SLOT, a cube and a slot of {layout.puzzle.id}, e.g. "
                              f"{layout.puzzle.cubes[0].name}:{next(iter(layout.slots))}; got {text!r}")
        return cube, slot

    if out.suffix.lower() != ".png":
        raise HrcoptError(f"--out must name a .png file, got {str(out)!r}")
    layout, _ = _layout(scene_puzzle(scene), puzzles)
    simulation = LabSimulation(scene, layout.puzzle)
    placed = layout.puzzle.empty_board()
    for text in (p.strip() for p in board.split(",") if p.strip()):
        cube, sep, slot = text.partition(":")
        if not sep:
            raise HrcoptError(f"--board takes CUBE:SLOT pairs, e.g. orange:B; got {text!r}")
        placed = placed.place(cube, slot)
    for slot, cube in placed.positions:
        simulation.set_down(cube, *layout.slots[slot])
    for text, option, show in ((hand, "--hand", hold_over), (arm, "--arm", carry_over)):
        if text:
            show(simulation, *pair(text, option))
    view = simulation.camera(camera)
    image = view.capture()
    view.close()
    calibration = CameraCalibration.load(scene.parent / f"{camera}.calibration.json")
    state = Perceiver(layout, calibration).perceive(image)

    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise HrcoptError(f"cannot encode the image of camera {camera!r} as PNG")
    atomic_write(output_file(out, "--out"), lambda tmp: tmp.write_bytes(png.tobytes()))
    typer.echo(f"{out}: {'exact' if state.exact else 'not exact'}: {state.describe()}")


@lab_app.command("run")
def lab_run(
    population: Path = typer.Option(..., "--population", help="The population: a fitted model.json or a population TOML."),
    participants: int = typer.Option(10, "--participants", help="Simulated participants."),
    db: Path = typer.Option(..., "--db", help="The study's SQLite file (created if missing; participants are added)."),
    scenes: Path = typer.Option(Path("lab-scenes"), "--scenes", help="The folder of the puzzles' scenes (written where missing)."),
    camera: str = typer.Option("robot", "--camera", help="The camera the robot perceives through: robot or overhead."),
    seed: int = typer.Option(1, "--seed", help="Seed of every draw."),
    protocol: str = typer.Option("paper", "--protocol", help=PROTOCOL_HELP),
    case: str | None = typer.Option(None, "--case", help="The protocol's puzzles under this one robot case: C1, C2 or C3 (on "
                                    "the population mean); default the protocol's conditions."),
    turn_limit: float = typer.Option(20.0, "--turn-limit", help="Seconds per human turn; a move not made in time is a pass."),
    truth: Path | None = typer.Option(None, "--truth", help="Write each participant's drawn probabilities here (JSON)."),
    record: Path | None = typer.Option(None, "--record", help="A folder to record each session in as MCAP (ROS 2 messages: "
                                       "the frames perceived, the boards, decisions, speech), SESSION.mcap; hrcopt robot "
                                       "replay plays one again."),
    hold: float = typer.Option(0.0, "--hold", help="The probability that a participant still holds the cube over its slot when "
                                                   "their turn ends (set down a moment later)."),
) -> None:
    """A study in the simulated lab: participants drawn from a population (as hrcopt study simulate draws them) play the
    protocol (Sec. 5.3.1's: the training puzzles, then three study puzzles under C2 and under C1, counterbalanced), each
    session in the scene of its puzzle through the robot's camera, perception and decision loop."""
    import time

    from hrcopt.cli.app import human_model_file, progress
    from hrcopt.lab.session import LabSessions
    from hrcopt.report.fit import write_json
    from hrcopt.study import StudyStore
    from hrcopt.progress import ProgressBar
    from hrcopt.study.simulate import simulate_study

    output_file(db, "--db")
    if truth is not None:
        output_file(truth, "--truth")
    output_folder(scenes, "--scenes", whole=False)
    if record is not None:
        output_folder(record, "--record", whole=False).mkdir(parents=True, exist_ok=True)
    plan = study_protocol(protocol, case)
    pop = human_model_file(population)
    store = StudyStore(db)
    began = time.perf_counter()
    with ProgressBar(participants * plan.sessions, progress(), "lab") as bar:
        lab = LabSessions(scenes, camera, seed, on_session=lambda sid, puzzle: bar.advance(f"{sid} ({puzzle})"), hold_probability=hold,
                          record=record)
        try:
            people = simulate_study(store, pop, participants, seed, None, turn_limit, protocol=plan, play=lab)
            frames, render_s, seen, moving = lab.frames, lab.render_s, lab.perception, lab.moving
        finally:
            lab.close()
            store.close()
    if truth is not None:
        write_json(truth, {"population": str(population), "seed": seed,
                           "participants": [{"id": p.id, "probabilities": p.probabilities, "sessions": list(p.sessions)} for p in people]})
    sessions = sum(len(p.sessions) for p in people)
    typer.echo(f"{len(people)} simulated participants ({sessions} sessions, under {' and '.join(plan.conditions)}) played in the "
               f"simulated lab into {db}")
    for name, tally, what in (("perception", seen, "looked at again"), ("hands moving", moving, "taken along the participants' moves")):
        counted = max(1, tally.right + tally.wrong + tally.unsure)
        typer.echo(f"{name}: {tally.right} frames exact and right ({100 * tally.right / counted:.1f} %), {tally.wrong} confidently "
                   f"wrong, {tally.unsure} unsure ({100 * tally.unsure / counted:.1f} %, {what})")
    typer.echo(f"{frames} frames rendered by camera {camera} in {render_s:.1f} s; {time.perf_counter() - began:.1f} s in all",
               err=True)


@lab_app.command("ros")
def lab_ros(
    scene: Path = typer.Argument(..., help="A scene.xml written by hrcopt lab scene."),
    participant: str = typer.Option(..., "--participant", help="The simulated participant's actions, one per human turn: g, w, b "
                                                               "(e.g. b,g,g)."),
    ros: int = typer.Option(2, "--ros", help="The ROS of the robot's node: 2 (hrcopt-ros2) or 1 (hrcopt-ros)."),
    camera: str = typer.Option("robot", "--camera", help="The scene's camera published: robot or overhead."),
    image_topic: str = typer.Option("/camera/image_raw", "--image-topic", help="The topic the frames are published on (the node's "
                                                                              "image_topic)."),
    node: str = typer.Option("hrcopt", "--node", help="The robot's node (its ~status, ~decision and ~turn_end topics)."),
    rate: float = typer.Option(5.0, "--rate", help="Frames published a second."),
    turn_limit: float = typer.Option(20.0, "--turn-limit", help="The node's turn limit (s): a move slower than it is not made."),
    seed: int = typer.Option(0, "--seed", help="Seed of where the participant sets each cube down."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Stand the simulated lab in for the robot's world on a ROS graph: publish the scene's camera frames, play the participant
    at the robot node's human turns (ending each on ~turn_end), and carry out the node's decisions in the scene; ends when the
    node's session is complete."""
    import numpy as np

    from hrcopt.lab.participant import ScriptedParticipant
    from hrcopt.lab.robot import SimRobot
    from hrcopt.lab.ros import LabOnRos, ros_transport
    from hrcopt.lab.scene import scene_puzzle
    from hrcopt.lab.simulation import LabSimulation
    from hrcopt.robot.perception import PuzzleState
    from hrcopt.study import PAPER_STUDY_DURATIONS

    layout, _ = _layout(scene_puzzle(scene), puzzles)
    simulation = LabSimulation(scene, layout.puzzle)
    player = ScriptedParticipant(simulation, [a.strip() for a in participant.split(",") if a.strip()], PAPER_STUDY_DURATIONS,
                                 np.random.default_rng(seed))
    view = simulation.camera(camera)
    transport = ros_transport(ros)
    lab = LabOnRos(transport, view, player, SimRobot(simulation, PAPER_STUDY_DURATIONS, sys.stderr), image_topic=image_topic,
                   node=node.strip("/"), rate_hz=rate, turn_limit_s=turn_limit)
    try:
        decisions = lab.run()
    finally:
        lab.close()
        view.close()
        transport.close()
    typer.echo(f"{len(decisions)} decisions of the node carried out in the scene; the board: "
               f"{PuzzleState.of_board(simulation.board()).describe()}")
