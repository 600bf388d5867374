"""The physics of the gutter-and-ball task (Sec. 3, after Ghadirzadeh et al., 2016): the ball
rolling on the gutter (:class:`GutterPhysics`) and the grip by which the two agents' angles
set the gutter's tilt (:class:`Grip`). Nothing here knows agents, rewards or learning.

* Geometry: the gutter is rigid and both agents grip it. The robot's end-effector is stiff,
  the human's arm compliant, so each acts like a torsional spring pulling the gutter toward
  its own angle; the gutter settles where the two torques balance,
  ``tilt = w * human_angle + (1 - w) * robot_angle`` with ``w = k_h / (k_h + k_r)`` the
  human's share of the stiffness (0.25 by default). The human's hand follows the rigid
  gutter, so the angle the human actually *holds* (their posture) is the tilt.
* The ball (a solid sphere rolling without slipping) obeys ``x'' = (5/7) g sin(tilt) - c x'``
  along the gutter (x from the centre C_g = 0, positive toward the robot's end, a positive
  tilt lowering that end), integrated by semi-implicit Euler in sub-steps of one step k;
  stops at both ends hold the ball in (inelastic by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrcopt.tasks.gutter._checks import count, number


def scalars(a: object, b: object, c: object = 0.0) -> bool:
    """Whether the values are plain numbers (the plain-float fast paths take them)."""
    return isinstance(a, (int, float)) and isinstance(b, (int, float)) and isinstance(c, (int, float))


@dataclass(frozen=True)
class GutterPhysics:
    """The ball on the gutter, in one dimension. ``length`` in m (the ball's centre moves in
    [-length/2, length/2], C_g = 0), ``friction`` c in 1/s (viscous rolling resistance),
    ``step`` the duration of one iteration k in s, integrated in ``substeps`` semi-implicit
    Euler steps; ``restitution`` e in [0, 1] of the stops (0: the ball stops dead)."""

    length: float = 1.0
    gravity: float = 9.81
    friction: float = 0.5
    step: float = 0.1
    substeps: int = 10
    restitution: float = 0.0

    ROLLING = 5.0 / 7.0  # a solid sphere rolling without slipping: a = (5/7) g sin(theta)

    def __post_init__(self) -> None:
        number(self.length, "gutter length (m)", 0.0, None, low_open=True)
        number(self.gravity, "gravity (m/s^2)", 0.0)
        number(self.friction, "friction (1/s)", 0.0)
        number(self.step, "step duration (s)", 0.0, None, low_open=True)
        count(self.substeps, "substeps")
        number(self.restitution, "restitution of the stops", 0.0, 1.0)

    @property
    def half_length(self) -> float:
        return self.length / 2.0

    def acceleration(self, velocity: np.ndarray | float, tilt: np.ndarray | float) -> np.ndarray:
        """x'' = (5/7) g sin(tilt) - c x' (tilt in degrees, positive: the robot's end is lower)."""
        return self.ROLLING * self.gravity * np.sin(np.radians(tilt)) - self.friction * np.asarray(velocity)

    def advance(self, position, velocity, tilt) -> tuple[np.ndarray, np.ndarray]:
        """The ball's (position, velocity) one step later with the gutter held at ``tilt``
        degrees (arrays broadcast; plain floats for three scalars). Semi-implicit Euler:
        v += a dt, then x += v dt; a ball that reaches a stop stays at it, its velocity
        reversed and scaled by the restitution."""
        if scalars(position, velocity, tilt):
            return self._advance_one(float(position), float(velocity), float(tilt))
        x, v, tilt = np.broadcast_arrays(np.asarray(position, dtype=float), np.asarray(velocity, dtype=float),
                                         np.asarray(tilt, dtype=float))
        x, v = x.copy(), v.copy()
        dt = self.step / self.substeps
        h = self.half_length
        for _ in range(self.substeps):
            v = v + self.acceleration(v, tilt) * dt
            x = x + v * dt
            hit = np.abs(x) >= h
            if np.any(hit):
                x = np.where(hit, np.sign(x) * h, x)
                v = np.where(hit, -self.restitution * v, v)
        return x, v

    def _advance_one(self, x: float, v: float, tilt: float) -> tuple[float, float]:
        """:meth:`advance` for one ball, in plain floats (the same arithmetic, for speed)."""
        return self.advance_tilts(x, v, (tilt,))[0]

    def advance_tilts(self, position: float, velocity: float, tilts) -> list[tuple[float, float]]:
        """:meth:`advance` of one ball from (position, velocity) for each of several tilts, in
        plain floats (the same arithmetic, for speed): a list of (position, velocity)."""
        dt = self.step / self.substeps
        h = self.half_length
        c, e, n = self.friction, self.restitution, self.substeps
        out = []
        for tilt in tilts:
            x, v = float(position), float(velocity)
            drive = self.ROLLING * self.gravity * math.sin(math.radians(tilt))
            for _ in range(n):
                v = v + (drive - c * v) * dt
                x = x + v * dt
                if abs(x) >= h:
                    x = math.copysign(h, x)
                    v = -e * v
            out.append((x, v))
        return out


@dataclass(frozen=True)
class Grip:
    """Both agents grip the rigid gutter; each pulls it toward its own angle with a stiffness,
    the human's share being ``human_share`` = k_h / (k_h + k_r). The gutter settles at the
    stiffness-weighted mean of the two angles, and the human's hand, following the gutter,
    holds that tilt (the human's posture)."""

    human_share: float = 0.25

    def __post_init__(self) -> None:
        number(self.human_share, "human share of the grip stiffness", 0.0, 1.0)

    def tilts(self, human_angle: float, robot_angles) -> list[float]:
        """:meth:`tilt` of one human angle with each of several robot angles, in plain floats."""
        w, h = self.human_share, float(human_angle)
        return [w * h + (1.0 - w) * float(a) for a in robot_angles]

    def tilt(self, human_angle, robot_angle) -> np.ndarray | float:
        """The gutter's tilt (degrees) for the two agents' angles (arrays broadcast)."""
        if scalars(human_angle, robot_angle):
            return self.tilts(human_angle, (robot_angle,))[0]
        return self.human_share * np.asarray(human_angle, dtype=float) + (1.0 - self.human_share) * np.asarray(robot_angle, dtype=float)
