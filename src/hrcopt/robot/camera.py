"""Where the robot's images come from (Fig. S1: "Nao's camera captures the markers"): a folder
of image files, an OpenCV video device. The ROS and NAOqi cameras live in
:mod:`hrcopt.robot.node` and :mod:`hrcopt.robot.nao`; the synthetic camera that renders a
state is :mod:`hrcopt.robot.synthetic`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.robot.files import read_image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


class CameraError(HrcoptError):
    """A camera that cannot give an image (no such device or folder, no image left...)."""


class Camera(Protocol):
    """An image source: ``capture()`` returns the next BGR image (uint8, H x W x 3)."""

    def capture(self) -> np.ndarray: ...

    def close(self) -> None: ...


class ImageFolderCamera:
    """The image files of a folder, one per capture, in name order (``images:DIR``)."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        if not self.directory.is_dir():
            raise CameraError(f"no image folder {str(self.directory)!r}")
        self.files = sorted(p for p in self.directory.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise CameraError(f"no image ({', '.join(IMAGE_SUFFIXES)}) in {str(self.directory)!r}")
        self.position = 0

    @property
    def remaining(self) -> int:
        return len(self.files) - self.position

    def capture(self) -> np.ndarray:
        if self.position >= len(self.files):
            raise CameraError(f"all {len(self.files)} images of {str(self.directory)!r} are used")
        path = self.files[self.position]
        self.position += 1
        return read_image(path)

    def close(self) -> None:
        pass


class OpenCVCamera:
    """A video device or stream read with OpenCV (``opencv:0``, ``opencv:/dev/video2``)."""

    def __init__(self, device: str | int) -> None:
        import cv2

        source: str | int = int(device) if isinstance(device, int) or str(device).isdigit() else str(device)
        self.capture_device = cv2.VideoCapture(source)
        if not self.capture_device.isOpened():
            raise CameraError(f"OpenCV cannot open the video device {device!r}")
        self.device = device

    def capture(self) -> np.ndarray:
        # the newest frame: drop what the driver buffered while the robot was busy
        for _ in range(4):
            self.capture_device.grab()
        ok, frame = self.capture_device.read()
        if not ok or frame is None:
            raise CameraError(f"the video device {self.device!r} gave no image")
        return frame

    def close(self) -> None:
        self.capture_device.release()
