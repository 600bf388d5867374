"""A Nao robot through NAOqi (``qi``, LibQi's Python bindings): the robot of the real experiment
(Sec. 5.3.1: "Nao did not move the cubes on its own (for human safety), but it was showing and
telling the human which cube should be moved and where by pointing it"; Supplementary Sec. 2:
"the robot will have to speak and move its arm to point out the cube to move").

* speech: ``ALTextToSpeech.say``;
* pointing: ``ALTracker.pointAt(effector, position, frame, max_speed)`` with the position in
  the robot's frame (``FRAME_ROBOT``), the left arm for targets on the robot's left (y > 0);
* camera: ``ALVideoDevice`` (top camera, VGA, BGR), ``getImageRemote``;
* the body (:class:`NaoPose`): at the start Autonomous Life off (``ALAutonomousLife``, so that it
  does not turn the head away from the board), ``ALMotion.wakeUp``, a posture
  (``ALRobotPosture.goToPosture``) and a head pitch that sees the board (``ALMotion``); at the
  end ``ALMotion.rest``.

The board's place in the robot's frame (:class:`BoardInRobot`) is measured once by the lab:
the position of board marker 0's centre (m) and the direction of the board's x axis
(docs/robot.md); ``hrcopt robot check-pointing`` points at the four board markers in turn and
fits a corrected one from where the experimenter says they are (:func:`fit_board_in_robot`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.robot.files import PerceptionError, read_json, write_json

FRAME_ROBOT = 2  # ALTracker / ALMotion frames: 0 torso, 1 world, 2 robot
TOP_CAMERA, VGA, BGR_COLOUR_SPACE = 0, 2, 13
DEFAULT_PORT = 9559
#: the default --board-in-robot: the sheet upright for the participant across the table from
#: the robot, marker 0 at the robot's front right (the picture in docs/robot.md)
DEFAULT_BOARD_IN_ROBOT = "0.62,-0.115,0,90"
#: Nao's HeadPitch joint range (rad; NAOqi's joint limits of Nao V5/V6: -38.5 to 29.5 degrees)
HEAD_PITCH_RANGE = (-0.6720, 0.5149)
#: the predefined postures of ALRobotPosture a Nao can hold for a session at a table
POSTURES = ("Stand", "StandInit", "StandZero", "Crouch", "Sit", "SitRelax")


class NaoError(HrcoptError):
    """A Nao that cannot be reached or used (bad address, missing service, bad image)."""


def _qi():
    try:
        import qi
    except ImportError:
        raise NaoError("the qi package (NAOqi's Python bindings) is not installed: pip install -e '.[robot]'") from None
    return qi


def parse_address(url: str) -> str:
    """``nao://HOST:PORT`` (port 9559 when left out) as qi's ``tcp://HOST:PORT``."""
    if not isinstance(url, str) or not url.startswith("nao://") or not url[6:]:
        raise NaoError(f"a Nao address must be nao://HOST:PORT, got {url!r}")
    host, _, port = url[6:].rpartition(":") if ":" in url[6:] else (url[6:], "", str(DEFAULT_PORT))
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise NaoError(f"a Nao address must be nao://HOST:PORT with a port in 1..65535, got {url!r}")
    return f"tcp://{host}:{int(port)}"


def connect(url: str):
    """A qi session connected to the Nao at ``url`` (``nao://HOST:PORT``)."""
    qi = _qi()
    session = qi.Session()
    address = parse_address(url)
    try:
        session.connect(address)
    except RuntimeError as exc:
        raise NaoError(f"cannot reach NAOqi at {address} ({exc})") from None
    return session


@dataclass(frozen=True)
class BoardInRobot:
    """Where the board lies in the robot's frame: board marker 0's centre at (x, y, z) m, and
    the board's x axis at ``yaw_deg`` from the robot's x axis (about z)."""

    x_m: float
    y_m: float
    z_m: float
    yaw_deg: float

    def to_robot(self, x_mm: float, y_mm: float, z_mm: float) -> list[float]:
        """A board point (mm) in the robot's frame (m)."""
        a = math.radians(self.yaw_deg)
        return [self.x_m + (math.cos(a) * x_mm - math.sin(a) * y_mm) / 1000, self.y_m + (math.sin(a) * x_mm + math.cos(a) * y_mm) / 1000,
                self.z_m + z_mm / 1000]


    def save(self, path: str | Path) -> Path:
        """Write it as a JSON object (x_m, y_m, z_m, yaw_deg), atomically."""
        return write_json(path, asdict(self))


def parse_board_in_robot(text: str) -> BoardInRobot:
    """``x,y,z,yaw`` (m, m, m, degrees), or a file written by ``hrcopt robot check-pointing``."""
    if text.endswith(".json"):
        try:
            doc = read_json(text, "board-in-robot file")
        except PerceptionError as exc:
            raise NaoError(str(exc)) from None
        keys = ("x_m", "y_m", "z_m", "yaw_deg")
        numbers = [float(v) for k in keys if isinstance(v := doc.get(k), int | float) and not isinstance(v, bool)]
        if set(doc) != set(keys) or len(numbers) != 4 or not all(math.isfinite(v) for v in numbers):
            raise NaoError(f"board-in-robot file {text!r} must hold the numbers {', '.join(keys)} and nothing else, got {doc}")
        return BoardInRobot(*numbers)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise NaoError(f"--board-in-robot must be x,y,z (m) and the angle of the board's x axis (degrees), or a .json file "
                       f"of hrcopt robot check-pointing, got {text!r}")
    return BoardInRobot(*values)


def fit_board_in_robot(board_mm: list[tuple[float, float]], robot_m: list[tuple[float, float, float]]) -> BoardInRobot:
    """The :class:`BoardInRobot` that best carries the board points ``board_mm`` (on the sheet,
    z = 0) to the robot-frame points ``robot_m`` (least squares: the rotation about z of the
    2-D Procrustes problem, the translation of the centroids, z their mean); exact when the
    points are a rotated and shifted copy of the board's."""
    if len(board_mm) != len(robot_m) or len(board_mm) < 2:
        raise NaoError(f"fitting the board's place needs 2 or more points on each side, got {len(board_mm)} and {len(robot_m)}")
    src = np.asarray(board_mm, float) / 1000
    dst = np.asarray(robot_m, float)
    cs, cd = src.mean(axis=0), dst[:, :2].mean(axis=0)
    a, b = src - cs, dst[:, :2] - cd
    yaw = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])), float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))
    c, s = math.cos(yaw), math.sin(yaw)
    origin = cd - np.array([c * cs[0] - s * cs[1], s * cs[0] + c * cs[1]])
    return BoardInRobot(float(origin[0]), float(origin[1]), float(dst[:, 2].mean()), math.degrees(yaw))


@dataclass(frozen=True)
class NaoPose:
    """How the Nao holds itself for a session: ``posture`` (one of :data:`POSTURES`, or None to
    keep the one it has), ``head_pitch_rad`` (down is positive; None: keep), both reached at
    ``speed`` (a fraction of the joints' maximum); ``rest``: ``ALMotion.rest`` at the end. The
    defaults: standing on the table, the head 0.5 rad (29 degrees) down: the top camera (about
    0.5 m above the table, tilted 1.2 degrees more, 47.6 degrees of vertical field) then sees the
    table from about 0.43 m in front of the feet on; the default board's nearer markers lie at
    0.48 m, its farther ones at 0.62 m (docs/robot.md)."""

    posture: str | None = "Stand"
    head_pitch_rad: float | None = 0.5
    speed: float = 0.5
    rest: bool = True

    def __post_init__(self) -> None:
        if self.posture is not None and self.posture not in POSTURES:
            raise NaoError(f"the posture must be one of {', '.join(POSTURES)} (or none), got {self.posture!r}")
        low, high = HEAD_PITCH_RANGE
        if self.head_pitch_rad is not None and not (math.isfinite(self.head_pitch_rad) and low <= self.head_pitch_rad <= high):
            raise NaoError(f"the head pitch must be in Nao's HeadPitch range {low}..{high} rad (down positive), got "
                           f"{self.head_pitch_rad!r}")
        if not 0 < self.speed <= 1:
            raise NaoError(f"the posture speed must be a fraction of the joints' speed in (0, 1], got {self.speed!r}")


def _service(session, name: str):
    try:
        return session.service(name)
    except RuntimeError as exc:
        raise NaoError(f"NAOqi has no service {name} ({exc})") from None


class NaoRobot:
    """Speech, pointing and the body of a Nao (``--robot nao://HOST:9559``): :meth:`wake` before
    the session, :meth:`close` (rest) after it, also after an error."""

    def __init__(self, session, board: BoardInRobot, max_speed: float = 0.5, pose: NaoPose = NaoPose()) -> None:
        if not 0 < max_speed <= 1:
            raise NaoError(f"max_speed must be a fraction of the joints' speed in (0, 1], got {max_speed!r}")
        self.session, self.board, self.max_speed, self.pose = session, board, max_speed, pose
        self.tts = _service(session, "ALTextToSpeech")
        self.tracker = _service(session, "ALTracker")
        self.motion = _service(session, "ALMotion")
        self.posture = _service(session, "ALRobotPosture") if pose.posture is not None else None
        try:
            self.life = session.service("ALAutonomousLife")
        except RuntimeError:  # a NAOqi without it (NAOqi 1.x, a simulated robot): nothing moves the head on its own
            self.life = None
        self.awake = False

    def wake(self) -> None:
        """Autonomous Life off, stiffness on (``wakeUp``), the posture, then the head pitch."""
        if self.life is not None and self.life.getState() != "disabled":
            self.life.setState("disabled")
        self.awake = True  # from here on, close() rests the robot
        self.motion.wakeUp()
        if self.posture is not None and not self.posture.goToPosture(self.pose.posture, self.pose.speed):
            raise NaoError(f"ALRobotPosture could not reach the posture {self.pose.posture!r} (is the robot free to move?)")
        if self.pose.head_pitch_rad is not None:
            self.motion.angleInterpolationWithSpeed("HeadPitch", self.pose.head_pitch_rad, self.pose.speed)

    def say(self, text: str) -> None:
        self.tts.say(text)

    def point_at(self, position: list[float]) -> None:
        """Point at ``position`` (m, the robot's frame) with the arm on its side."""
        self.tracker.pointAt("LArm" if position[1] > 0 else "RArm", position, FRAME_ROBOT, self.max_speed)

    def act(self, decision) -> None:
        """Point at the cube to move, then at its slot, and say the sentence (A_{r,g}, A_{r,c});
        for A_{r,w} only say that it passes."""
        for target in decision.point_at:
            self.point_at(self.board.to_robot(target.x_mm, target.y_mm, target.z_mm))
        self.say(decision.says)

    def close(self) -> None:
        if self.awake and self.pose.rest:
            self.motion.rest()
        self.awake = False


class NaoCamera:
    """Nao's top camera at 640 x 480 through ``ALVideoDevice`` (``--camera nao``)."""

    def __init__(self, session, name: str = "hrcopt", fps: int = 5) -> None:
        self.video = _service(session, "ALVideoDevice")
        self.handle = self.video.subscribeCamera(name, TOP_CAMERA, VGA, BGR_COLOUR_SPACE, fps)

    def capture(self) -> np.ndarray:
        image = self.video.getImageRemote(self.handle)
        if not image or len(image) < 7:
            raise NaoError(f"ALVideoDevice gave no image for {self.handle!r}")
        width, height, layers, data = int(image[0]), int(image[1]), int(image[2]), image[6]
        data = bytes(data)
        if layers != 3 or len(data) != width * height * 3:
            raise NaoError(f"ALVideoDevice gave a {width} x {height} x {layers} image of {len(data)} bytes; expected BGR, 3 bytes a pixel")
        return np.frombuffer(data, np.uint8).reshape(height, width, 3).copy()

    def close(self) -> None:
        self.video.unsubscribe(self.handle)
