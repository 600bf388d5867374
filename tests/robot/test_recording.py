"""Recording a robot session as MCAP and replaying it (:mod:`hrcopt.robot.recording`): the
offline ``robot run --record`` over rendered images of Table 3's session b, g, g of puzzle two
opens with the ``mcap`` reader (the ros2 profile, a ros2msg schema and CDR on every topic, the
count of every topic's messages as the loop played them) and decodes to the session: every
frame the loop perceived on with the board the renderer's truth gives, the robot's c, w and the
completion with Table 3's 140 s, the slot it pointed at. ``robot replay`` reproduces every
decision; a recording with one decision changed is reported and exits 1. A session stopped
midway keeps its recording, and the resumed session's recording replays from where it began."""

from __future__ import annotations

import json
import shutil

import pytest

from hrcopt.cli.main import run_app
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.recording import IMAGE_TOPIC, SCHEMAS, TOPICS
from hrcopt.study import StudyStore

from .conftest import PUZZLES

pytest.importorskip("mcap_ros2", reason="recording needs mcap-ros2-support: pip install -e '.[test]'")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def session_images(tmp_path, capsys):
    """The rendered images of Table 3's session b, g, g of puzzle two: 5 boards, 3 still frames
    of each (the settle rule's least)."""
    images = tmp_path / "session"
    code, _, err = run(capsys, "board", "render", "puzzle-2", "--human-actions", "b,g,g", "--out", str(images))
    assert code == 0, err
    return images


def summary_of(path):
    from mcap.reader import make_reader

    with path.open("rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
    channels = {c.topic: (summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].encoding, c.message_encoding,
                          summary.statistics.channel_message_counts[cid]) for cid, c in summary.channels.items()}
    return header, summary, channels


def decoded(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(channel.topic, msg) for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=True)]


def test_a_recorded_session_opens_with_the_mcap_reader_and_holds_what_the_loop_saw_decided_and_said(capsys, tmp_path,
                                                                                                      session_images):
    record = tmp_path / "session.mcap"
    code, out, err = run(capsys, "robot", "run", "--camera", f"images:{session_images}", "--db", str(tmp_path / "study.sqlite"),
                         "--record", str(record))
    assert code == 0, err
    assert "Puzzle complete in 3 turns, task time 140 s." in out
    assert not list(tmp_path.glob(".session.mcap.*"))  # the file beside it was renamed into place
    header, summary, channels = summary_of(record)
    assert header.profile == "ros2"
    # 5 settled looks of 3 frames: the first look, the human's b, the orange cube taken off, the two g's; 3 turns
    assert channels == {
        IMAGE_TOPIC: ("sensor_msgs/msg/CompressedImage", "ros2msg", "cdr", 15),
        "/hrcopt/board": ("std_msgs/msg/String", "ros2msg", "cdr", 15),
        "/hrcopt/turn_end": ("std_msgs/msg/String", "ros2msg", "cdr", 3),
        "/hrcopt/move": ("std_msgs/msg/String", "ros2msg", "cdr", 3),
        "/hrcopt/decision": ("std_msgs/msg/String", "ros2msg", "cdr", 3),
        "/hrcopt/turns": ("std_msgs/msg/String", "ros2msg", "cdr", 3),
        "/hrcopt/say": ("std_msgs/msg/String", "ros2msg", "cdr", 3),
        "/hrcopt/point_at": ("geometry_msgs/msg/PointStamped", "ros2msg", "cdr", 1),
    }
    assert {s.name: s.data.decode() for s in summary.schemas.values()} == SCHEMAS and set(channels) == set(TOPICS)
    messages = decoded(record)
    truth = json.loads((session_images / "truth.json").read_text())
    frames = [m for topic, m in messages if topic == IMAGE_TOPIC]
    assert [f.format for f in frames] == ["png"] * 15 and all(bytes(f.data[:4]) == b"\x89PNG" for f in frames)
    # each frame stamped when it was taken: a look's frames 0.5 s apart (recorded images: the pauses' time)
    stamps = [f.header.stamp.sec + f.header.stamp.nanosec / 1e9 for f in frames]
    assert [round(b - a, 3) for a, b in zip(stamps, stamps[1:])][:2] == [0.5, 0.5]
    boards = [json.loads(m.data) for topic, m in messages if topic == "/hrcopt/board"]
    assert [(b["exact"], b["slots"]) for b in boards] == [(True, t["slots"]) for t in truth]
    decisions = [json.loads(m.data) for topic, m in messages if topic == "/hrcopt/decision"]
    assert [(d["human_action"], d["robot_action"], d["task_time_s"]) for d in decisions] == [("b", "c", 80), ("g", "w", 120),
                                                                                             ("g", None, 140)]
    assert all(set(d["utilities"]) == {"g", "w", "c"} for d in decisions[:2])  # Eq. 12 of each robot action, under C2
    said = [m.data for topic, m in messages if topic == "/hrcopt/say"]
    assert said == ["Take the orange cube off slot B.", "I pass my turn.", "The puzzle is complete."]
    (point,) = [m for topic, m in messages if topic == "/hrcopt/point_at"]
    assert point.header.frame_id == "board"
    x, y = BoardLayout.from_puzzle(PUZZLES["puzzle-2"]).slots["B"]
    assert (point.point.x, point.point.y, point.point.z) == pytest.approx((x / 1000, y / 1000, 0.040))  # the top of the cube
    turns = [json.loads(m.data) for topic, m in messages if topic == "/hrcopt/turns"]
    assert [(t["k"], t["human_action"], t["robot_action"], t["iteration_time_s"]) for t in turns] == [
        (1, "b", "c", 80), (2, "g", "w", 40), (3, "g", None, 20)]
    code, out, err = run(capsys, "robot", "replay", str(record))
    assert code == 0, err
    assert out == f"{record}: 3 of 3 decisions replayed, every one the same\n"


def tamper(source, target, turn, **changes):
    """``source`` written anew to ``target`` with the decision of ``turn`` changed (the mcap
    reader and mcap-ros2-support's writer, as a tool editing a bag would)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from mcap_ros2.writer import Writer

    with source.open("rb") as stream, target.open("wb") as out:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        writer = Writer(out)
        for m in reader.iter_metadata():
            writer.add_metadata(m.name, m.metadata)
        schemas = {}
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            if schema.name not in schemas:
                schemas[schema.name] = writer.register_msgdef(schema.name, schema.data.decode())
            if channel.topic == "/hrcopt/decision":
                doc = json.loads(msg.data)
                if doc["turn"] == turn:
                    doc.update(changes)
                value = {"data": json.dumps(doc)}
            elif channel.topic == IMAGE_TOPIC:
                value = {"header": {"stamp": {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec},
                                    "frame_id": msg.header.frame_id}, "format": msg.format, "data": bytes(msg.data)}
            elif channel.topic == "/hrcopt/point_at":
                value = {"header": {"stamp": {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec},
                                    "frame_id": msg.header.frame_id}, "point": {"x": msg.point.x, "y": msg.point.y, "z": msg.point.z}}
            else:
                value = {"data": msg.data}
            writer.write_message(channel.topic, schemas[schema.name], value, log_time=message.log_time,
                                 publish_time=message.publish_time)
        writer.finish()


def test_a_recording_with_a_decision_changed_is_reported_and_replay_exits_1(capsys, tmp_path, session_images):
    record, changed = tmp_path / "session.mcap", tmp_path / "changed.mcap"
    code, _, err = run(capsys, "robot", "run", "--camera", f"images:{session_images}", "--db", str(tmp_path / "study.sqlite"),
                       "--record", str(record))
    assert code == 0, err
    tamper(record, changed, 1, robot_action="w", robot_cube=None, robot_slot=None)
    code, out, err = run(capsys, "robot", "replay", str(changed))
    assert code == 1
    assert out.splitlines() == [
        'differs: decision 1 (turn 1): robot_action "w" -> "c"; robot_cube null -> "orange"; robot_slot null -> "B"',
        f"{changed}: 3 of 3 decisions replayed, 1 difference"]
    tamper(record, changed, 3, task_time_s=160)  # C1's total in Table 3
    code, out, err = run(capsys, "robot", "replay", str(changed), "--json")
    assert code == 1 and json.loads(out)["differences"] == ["decision 3 (turn 3): task_time_s 160 -> 140.0"]


def test_a_session_stopped_midway_keeps_its_recording_and_the_resumed_one_replays_from_where_it_began(capsys, tmp_path,
                                                                                                     session_images):
    first, rest = tmp_path / "first", tmp_path / "rest"
    first.mkdir(), rest.mkdir()
    frames = sorted(p.name for p in session_images.glob("*.png"))  # 3 still frames of each of the 5 boards
    for name in frames[:12]:
        shutil.copy(session_images / name, first / name)
    for name in frames[9:]:  # the resumed session looks at the board, then sees the last move
        shutil.copy(session_images / name, rest / name)
    db = tmp_path / "study.sqlite"
    code, out, err = run(capsys, "robot", "run", "--camera", f"images:{first}", "--db", str(db), "--record",
                         str(tmp_path / "first.mcap"))
    assert code == 2 and "all 12 images" in err
    _, _, channels = summary_of(tmp_path / "first.mcap")
    assert channels["/hrcopt/decision"][3] == 2 and channels[IMAGE_TOPIC][3] == 12
    code, out, err = run(capsys, "robot", "replay", str(tmp_path / "first.mcap"))
    assert code == 0 and "2 of 2 decisions replayed, every one the same" in out, out + err
    (session,) = StudyStore(str(db)).query("SELECT id FROM sessions")
    code, out, err = run(capsys, "robot", "run", "--camera", f"images:{rest}", "--db", str(db), "--session", session["id"],
                         "--record", str(tmp_path / "rest.mcap"))
    assert code == 0 and "Puzzle complete in 3 turns, task time 140 s." in out, err
    code, out, err = run(capsys, "robot", "replay", str(tmp_path / "rest.mcap"), "--json")
    assert code == 0, err
    replayed = json.loads(out)["replayed"]
    assert [(d["turn"], d["human_action"], d["robot_action"], d["task_time_s"]) for d in replayed] == [(3, "g", None, 140)]


def test_a_task_session_from_json_lines_is_recorded_and_replayed(capsys, tmp_path):
    from .test_cli_robot import HANDOVER, WORKER

    lines, record = tmp_path / "worker.jsonl", tmp_path / "handover.mcap"
    lines.write_text("\n".join(WORKER) + "\n")
    code, out, err = run(capsys, "robot", "run", "--scenario", str(HANDOVER), "--source", f"json:{lines}", "--db",
                         str(tmp_path / "study.sqlite"), "--record", str(record))
    assert code == 0, err
    _, _, channels = summary_of(record)
    assert IMAGE_TOPIC not in channels and channels["/hrcopt/move"][3] == channels["/hrcopt/decision"][3] == 4
    code, out, err = run(capsys, "robot", "replay", str(record), "--scenario", str(HANDOVER))
    assert code == 0 and "4 of 4 decisions replayed, every one the same" in out, out + err


@pytest.mark.parametrize("args, message", [
    (["run", "--camera", "images:x", "--record", "session.bag"], "a recording is an MCAP file: expected FILE.mcap, got 'session.bag'"),
    (["run", "--camera", "images:x", "--record", "no/such/folder/s.mcap"], "--record: cannot write 'no/such/folder/s.mcap'"),
    (["replay", "missing.mcap"], "no recording at 'missing.mcap'; expected an MCAP file written with --record"),
])
def test_a_bad_recording_path_is_one_line_exit_2(capsys, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "robot", *args, *(["--db", "study.sqlite"] if args[0] == "run" else []))
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_a_file_that_is_not_mcap_is_refused_naming_it(capsys, tmp_path):
    (tmp_path / "notes.mcap").write_text("not a recording\n")
    code, out, err = run(capsys, "robot", "replay", str(tmp_path / "notes.mcap"))
    assert code == 2 and err.count("\n") == 1 and f"{tmp_path / 'notes.mcap'} is not a readable MCAP recording" in err, err
