"""Perception benchmark (Supplementary Sec. 2, Fig. S1: the robot's camera, ArUco markers, the
state of the puzzle): renders scenes of the shipped puzzles with the synthetic camera (random
board states and camera poses, perspective, lens blur, sensor noise, uneven light, partial
occlusion) and perceives each.

Reports the share of scenes whose state is recognised exactly (target >= 99.5 %), the share
recognised wrongly (a cube said to be somewhere it is not: target 0; when unsure, the
perceiver says so), and the time per frame on one core (target <= 15 ms; OpenCV limited to one
thread; wall-clock and this thread's CPU time, which a busy machine does not inflate; rendering
is not timed). Ends with one JSON line.

Then two kinds of hard scene, ``--hard`` of each, counted apart (target: 0 confident wrong in
each kind): *held*, a cube held 25-120 mm above an empty slot (it must not be placed in it);
*square-on*, a camera (true focal length 606 px, no calibration) tilted 0-3 degrees from looking
straight down (the perceiver must refuse the view, asking for a calibration, or read it right).

Then two kinds of moving scene, ``--moving`` sequences of each: frames 0.5 s apart (the robot
loop's) while a person's hand moves, then three with the hand gone, read by the loop's settle
rule (:class:`hrcopt.robot.perception.Settling`, its defaults: the same exact board in 3 frames
over 1 s). *moving_hand*: a hand 30-120 mm above the sheet sweeps over two or three points of
the board at 0.1-0.6 m/s, pausing up to 0.6 s at each, on a still board; *carried*: a hand
lifts a free cube 0.5-40 mm, carries it at 0.1-0.4 m/s over the empty slots that are not its
goal, 0.5-8 mm above each (a height a frame alone cannot tell from a placed cube's), pausing up
to 0.6 s there (a person choosing where to put it), sets it down in an empty slot and leaves.
Per kind: the sequences whose settled board was ever wrong (target 0), right at the end, never
settled; and the frames that, decided on alone, would have been wrong.

    python bench/perception.py [--scenes 1000] [--hard 200] [--moving 100] [--seed 0] [--width 640 --height 480]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np


def random_board(puzzle, rng):
    """A random reachable board: some cubes in some slots (right or wrong), the rest free."""
    board = puzzle.empty_board()
    for _ in range(int(rng.integers(0, puzzle.size + 1))):
        cube = board.free_cubes[int(rng.integers(len(board.free_cubes)))]
        slot = board.empty_slots[int(rng.integers(len(board.empty_slots)))]
        board = board.place(cube, slot)
    return board


def wrong_cubes(seen, truth) -> list[str]:
    """Cubes the perceiver placed definitely (in a slot, off the board) other than the truth."""
    wrong = [c for s, c in seen.slots if truth.by_slot.get(s) != c]
    wrong += [c for c in seen.off_board if c not in truth.off_board]
    return wrong


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=1000)
    parser.add_argument("--hard", type=int, default=200)
    parser.add_argument("--moving", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args(argv)

    import cv2

    from hrcopt.robot.board import BoardLayout
    from hrcopt.robot.synthetic import Noise, SyntheticCamera
    from hrcopt.robot.perception import Perceiver, PuzzleState
    from hrcopt.study.puzzles import load_puzzles

    cv2.setNumThreads(1)
    puzzles = [p for p in load_puzzles().values() if p.kind == "study"]
    focal = 545.0 * args.width / 640
    cameras = {p.id: SyntheticCamera(BoardLayout.from_puzzle(p), args.width, args.height, focal) for p in puzzles}
    perceivers = {p.id: Perceiver(BoardLayout.from_puzzle(p)) for p in puzzles}
    rng = np.random.default_rng(args.seed)
    exact = wrong = unsure = occluded = 0
    times: list[float] = []
    cpu_times: list[float] = []  # this thread's CPU time: what one core spends, whatever the load
    failures: list[dict] = []
    for k in range(args.scenes):
        puzzle = puzzles[int(rng.integers(len(puzzles)))]
        camera = cameras[puzzle.id]
        board = random_board(puzzle, rng)
        placements = camera.placements_for(board, rng)
        pose = camera.random_pose(rng, placements)
        noise = Noise.realistic(rng)
        image, truth = camera.render(placements, pose, noise, rng, PuzzleState.of_board(board))
        occluded += noise.occlusion
        start, cpu = time.perf_counter(), time.thread_time()
        seen = perceivers[puzzle.id].perceive(image)
        times.append(time.perf_counter() - start)
        cpu_times.append(time.thread_time() - cpu)
        bad = wrong_cubes(seen, truth.state)
        if bad:
            wrong += 1
        elif seen.exact and (seen.slots, seen.off_board) == (truth.state.slots, truth.state.off_board):
            exact += 1
        else:
            unsure += 1
        if (bad or not seen.exact) and len(failures) < 20:
            failures.append({"scene": k, "puzzle": puzzle.id, "wrong": bad, "noise": noise.__dict__, "pose": pose.__dict__, "seen": seen.describe(), "truth": truth.state.describe()})
    for f in failures:
        print(json.dumps(f), file=sys.stderr)
    ms = [t * 1000 for t in times]
    result = {
        "scenes": args.scenes, "size": f"{args.width}x{args.height}", "seed": args.seed,
        "exact_share": round(exact / args.scenes, 4), "wrong_share": round(wrong / args.scenes, 4),
        "unsure_share": round(unsure / args.scenes, 4), "occluded_scenes": occluded,
        "ms_per_frame_mean": round(statistics.fmean(ms), 2), "ms_per_frame_median": round(statistics.median(ms), 2), "ms_per_frame_p99": round(float(np.percentile(ms, 99)), 2),
        "cpu_ms_per_frame_mean": round(statistics.fmean(cpu_times) * 1000, 2),
        "cpu_ms_per_frame_p99": round(float(np.percentile(cpu_times, 99)) * 1000, 2),
        "opencv": cv2.__version__, "threads": cv2.getNumThreads(), "load_average": round(os.getloadavg()[0], 2),
    }
    result["kinds"] = hard_scenes(args, puzzles, cameras, perceivers, rng)
    result["kinds"].update(moving_scenes(args, puzzles, cameras, perceivers, rng))
    print(json.dumps(result))
    return 0


def hard_scenes(args, puzzles, cameras, perceivers, rng) -> dict:
    """Held-cube and square-on scenes: per kind, how many were read right (exact and true),
    refused or unsure, and confidently wrong."""
    from hrcopt.robot.board import BoardLayout
    from hrcopt.robot.camera import CameraError
    from hrcopt.robot.synthetic import CameraPose, CubePlacement, Noise, SyntheticCamera
    from hrcopt.robot.perception import PerceptionError, PuzzleState

    kinds = {"held": {"right": 0, "unsure": 0, "refused": 0, "wrong": 0},
             "square_on": {"right": 0, "unsure": 0, "refused": 0, "wrong": 0}}
    long_lens = {p.id: SyntheticCamera(BoardLayout.from_puzzle(p), args.width, args.height, 606.0 * args.width / 640) for p in puzzles}
    for kind in kinds:
        done = 0
        while done < args.hard:
            puzzle = puzzles[int(rng.integers(len(puzzles)))]
            board = random_board(puzzle, rng)
            if kind == "held":
                if not board.free_cubes or not board.empty_slots:
                    continue
                camera = cameras[puzzle.id]
                placements = camera.placements_for(board, rng)
                cube = board.free_cubes[int(rng.integers(len(board.free_cubes)))]
                x, y = camera.layout.slots[board.empty_slots[int(rng.integers(len(board.empty_slots)))]]
                placements[cube] = CubePlacement(x + rng.uniform(-6, 6), y + rng.uniform(-6, 6), float(rng.uniform(-20, 20)),
                                                 float(rng.uniform(25, 120)))
                try:
                    pose = camera.random_pose(rng, placements)
                except CameraError:  # no pose shows the held cube whole: draw another scene
                    continue
                image, truth = camera.render(placements, pose, Noise.realistic(rng), rng)
            else:
                camera = long_lens[puzzle.id]
                placements = camera.placements_for(board, rng)
                lay = camera.layout
                pose = CameraPose.looking_at((lay.width_mm / 2, lay.height_mm / 2), float(rng.uniform(420, 650)),
                                             float(rng.uniform(0, 3)), float(rng.uniform(0, 360)), float(rng.uniform(-10, 10)))
                image, truth = camera.render(placements, pose, Noise.realistic(rng), rng, PuzzleState.of_board(board))
            done += 1
            try:
                seen = perceivers[puzzle.id].perceive(image)
            except PerceptionError:
                kinds[kind]["refused"] += 1
                continue
            bad = wrong_cubes(seen, truth.state)
            if bad:
                kinds[kind]["wrong"] += 1
                print(json.dumps({"kind": kind, "puzzle": puzzle.id, "wrong": bad, "pose": pose.__dict__,
                                  "placements": {c: p.__dict__ for c, p in placements.items()}, "seen": seen.describe(),
                                  "truth": truth.state.describe()}), file=sys.stderr)
            elif seen.exact and (seen.slots, seen.off_board) == (truth.state.slots, truth.state.off_board):
                kinds[kind]["right"] += 1
            else:
                kinds[kind]["unsure"] += 1
    return kinds


def moving_scenes(args, puzzles, cameras, perceivers, rng) -> dict:
    """Moving-hand and carried-cube sequences (the module's doc): per kind, the sequences whose
    settled board was ever wrong, right at the end, never settled; the frames wrong alone."""
    from dataclasses import replace

    from hrcopt.robot.camera import CameraError
    from hrcopt.robot.perception import PerceptionError, PuzzleState, Settling
    from hrcopt.robot.synthetic import HandMove, Noise, moving_hand_frames

    frame_s = 0.5
    kinds = {}
    for kind in ("moving_hand", "carried"):
        counts = {"sequences": 0, "settled_wrong": 0, "settled_right": 0, "never_settled": 0, "frames": 0, "frames_wrong_alone": 0}
        while counts["sequences"] < args.moving:
            puzzle = puzzles[int(rng.integers(len(puzzles)))]
            board = random_board(puzzle, rng)
            camera = cameras[puzzle.id]
            lay = camera.layout
            placements = camera.placements_for(board, rng)
            carried = None
            if kind == "moving_hand":
                z = float(rng.uniform(30, 120))
                inner = [(float(rng.uniform(0, lay.width_mm)), float(rng.uniform(0, lay.height_mm)), z) for _ in range(int(rng.integers(2, 4)))]
                points = [(inner[0][0], -80.0, z), *inner, (inner[-1][0], -120.0, z)]
                move = HandMove(tuple(points), float(rng.uniform(100, 600)), (0.0, *rng.uniform(0, 0.6, len(inner)).tolist(), 0.0))
            else:
                if not board.free_cubes or not board.empty_slots:
                    continue
                carried = board.free_cubes[int(rng.integers(len(board.free_cubes)))]
                empty = list(board.empty_slots)
                goal = empty.pop(int(rng.integers(len(empty))))
                rng.shuffle(empty)
                rest, lift = placements[carried], float(rng.uniform(0.5, 40))
                points = [(rest.x_mm, rest.y_mm, 0.0), (rest.x_mm, rest.y_mm, lift)]
                hovers = [0.0, 0.0]
                for slot in [*empty[:2], goal]:
                    x, y = lay.slots[slot]
                    points.append((x + float(rng.uniform(-4, 4)), y + float(rng.uniform(-4, 4)), float(rng.uniform(0.5, 8))))
                    hovers.append(float(rng.uniform(0, 0.6)))
                points.append((points[-1][0], points[-1][1], 0.0))  # set down in the goal slot, let go
                hovers.append(float(rng.uniform(0, 0.4)))
                points.append((points[-1][0], -120.0, 60.0))  # the hand leaves
                hovers.append(0.0)
                move = HandMove(tuple(points), float(rng.uniform(100, 400)), tuple(hovers), release=len(points) - 2)
            try:
                pose = camera.random_pose(rng, placements)
                images, truths = moving_hand_frames(camera, placements, pose, replace(Noise.realistic(rng), occlusion=False), rng, move,
                                                    carried=carried, frame_s=frame_s)
            except CameraError:  # no pose sees the board, or the hand's path leaves the camera's front: draw another
                continue
            counts["sequences"] += 1
            settling, ever_wrong, settled = Settling(), False, None
            for k, (image, truth) in enumerate(zip(images, truths)):
                whole = camera.state_of(truth.placements)  # what is where, seen or not (a cube carried over the board: ambiguous)
                try:
                    seen = perceivers[puzzle.id].perceive(image)
                except PerceptionError:
                    seen = PuzzleState(puzzle.id, unseen=tuple(c.name for c in puzzle.cubes), ambiguous=(("board", "refused"),))
                counts["frames"] += 1
                counts["frames_wrong_alone"] += bool(seen.exact and wrong_cubes(seen, whole))
                settled = settling.add(seen, k * frame_s)
                if settled is not None and wrong_cubes(settled, whole):
                    ever_wrong = True
                    print(json.dumps({"kind": kind, "puzzle": puzzle.id, "frame": k, "seen": settled.describe(),
                                      "truth": whole.describe()}), file=sys.stderr)
            final = camera.state_of(truths[-1].placements)
            if ever_wrong:
                counts["settled_wrong"] += 1
            elif settled is not None and (settled.slots, settled.off_board) == (final.slots, final.off_board):
                counts["settled_right"] += 1
            else:
                counts["never_settled"] += 1
        kinds[kind] = counts
    return kinds


if __name__ == "__main__":
    sys.exit(main())
