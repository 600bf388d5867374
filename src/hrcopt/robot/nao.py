"""A Nao robot through NAOqi (``qi``, LibQi's Python bindings): the robot of the real experiment
(Sec. 5.3.1: "Nao did not move the cubes on its own (for human safety), but it was showing and
telling the human which cube should be moved and where by pointing it"; Supplementary Sec. 2:
"the robot will have to speak and move its arm to point out the cube to move").

* speech: ``ALTextToSpeech.say``;
* pointing: ``ALTracker.pointAt(effector, position, frame, max_speed)`` with the position in
  the robot's frame (``FRAME_ROBOT``), the left arm for targets on the robot's left (y > 0);
* camera: ``ALVideoDevice`` (top camera, VGA, BGR), ``getImageRemote``.

The board's place in the robot's frame (:class:`BoardInRobot`) is measured once by the lab:
the position of board marker 0's centre (m) and the direction of the board's x axis
(docs/robot.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrcopt.errors import HrcoptError

FRAME_ROBOT = 2  # ALTracker / ALMotion frames: 0 torso, 1 world, 2 robot
TOP_CAMERA, VGA, BGR_COLOUR_SPACE = 0, 2, 13
DEFAULT_PORT = 9559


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


def parse_board_in_robot(text: str) -> BoardInRobot:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise NaoError(f"--board-in-robot must be x,y,z (m) and the angle of the board's x axis (degrees), got {text!r}")
    return BoardInRobot(*values)


def _service(session, name: str):
    try:
        return session.service(name)
    except RuntimeError as exc:
        raise NaoError(f"NAOqi has no service {name} ({exc})") from None


class NaoRobot:
    """Speech and pointing on a Nao (``--robot nao://HOST:9559``)."""

    def __init__(self, session, board: BoardInRobot, max_speed: float = 0.5) -> None:
        if not 0 < max_speed <= 1:
            raise NaoError(f"max_speed must be a fraction of the joints' speed in (0, 1], got {max_speed!r}")
        self.board, self.max_speed = board, max_speed
        self.tts = _service(session, "ALTextToSpeech")
        self.tracker = _service(session, "ALTracker")

    def say(self, text: str) -> None:
        self.tts.say(text)

    def act(self, decision) -> None:
        """Point at the cube to move, then at its slot, and say the sentence (A_{r,g}, A_{r,c});
        for A_{r,w} only say that it passes."""
        for target in decision.point_at:
            position = self.board.to_robot(target.x_mm, target.y_mm, target.z_mm)
            self.tracker.pointAt("LArm" if position[1] > 0 else "RArm", position, FRAME_ROBOT, self.max_speed)
        self.say(decision.says)

    def close(self) -> None:
        pass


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
