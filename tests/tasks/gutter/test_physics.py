"""The physics of the gutter (Sec. 3): a ball rolling without slipping, x'' = (5/7) g sin(tilt) - c x',
integrated by semi-implicit Euler with stops at both ends, and the grip that sets the tilt."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.tasks.gutter import Grip, GutterPhysics

from .conftest import assert_refused_naming

positions = st.floats(-0.5, 0.5, allow_nan=False)
speeds = st.floats(-2.0, 2.0, allow_nan=False)
tilts = st.floats(-45.0, 45.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(positions)
def test_level_gutter_keeps_a_still_ball_still(x):
    x2, v2 = GutterPhysics().advance(x, 0.0, 0.0)
    assert x2 == x and v2 == 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(1.0, 30.0))
def test_tilt_accelerates_the_ball_downhill(x, tilt):
    physics = GutterPhysics()
    for sign in (1.0, -1.0):
        x2, v2 = physics.advance(x, 0.0, sign * tilt)
        assert sign * v2 > 0 and sign * (x2 - x) > 0
        # from rest, one step of x'' = (5/7) g sin(theta) - c x' gives v within friction of a*T
        a = 5 / 7 * 9.81 * math.sin(math.radians(tilt))
        assert a * physics.step * math.exp(-physics.friction * physics.step) * 0.99 <= abs(v2) <= a * physics.step * 1.0001


def test_steeper_tilt_accelerates_more():
    physics = GutterPhysics()
    v = [physics.advance(0.0, 0.0, t)[1] for t in (5.0, 10.0, 20.0, 30.0)]
    assert all(a < b for a, b in zip(v, v[1:]))


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.1, 0.1), st.floats(-0.3, 0.3).filter(lambda v: abs(v) > 1e-3))  # never reaches a stop
def test_friction_dissipates_energy_geometrically_on_a_level_gutter(x, v):
    """Level gutter, no stop reached: each sub-step multiplies the speed by (1 - c dt), so
    after one step v = v0 (1 - c dt)^n and x = x0 + dt v0 sum_{i=1..n} (1 - c dt)^i; the
    kinetic energy only decreases."""
    physics = GutterPhysics()
    dt = physics.step / physics.substeps
    r = 1 - physics.friction * dt
    x2, v2 = physics.advance(x, v, 0.0)
    assert v2 == pytest.approx(v * r**physics.substeps, rel=1e-12)
    assert x2 == pytest.approx(x + dt * v * sum(r**i for i in range(1, physics.substeps + 1)), abs=1e-12)
    energy = [v * v]
    for _ in range(10):
        x, v = physics.advance(x, v, 0.0)
        energy.append(v * v)
    assert all(b < a for a, b in zip(energy, energy[1:]))


@settings(max_examples=80, deadline=None)
@given(positions, speeds, tilts)
def test_stops_hold_the_ball_in(x, v, tilt):
    physics = GutterPhysics()
    for _ in range(20):
        x, v = physics.advance(x, v, tilt)
        assert -physics.half_length <= x <= physics.half_length


@pytest.mark.parametrize("restitution", [0.0, 0.3, 1.0])
def test_a_stop_reverses_the_ball_scaled_by_the_restitution(restitution):
    """One Euler sub-step on a level gutter: v1 = v0 (1 - c dt), x1 = x0 + v1 dt beyond the
    stop, so the ball rests at the stop with velocity -e v1 (its energy scaled by e^2)."""
    physics = GutterPhysics(substeps=1, restitution=restitution)
    x0, v0 = 0.45, 1.0
    v1 = v0 * (1 - physics.friction * physics.step)
    assert x0 + v1 * physics.step >= physics.half_length
    x, v = physics.advance(x0, v0, 0.0)
    assert x == physics.half_length
    assert v == pytest.approx(-restitution * v1, abs=1e-15)


def test_ball_rests_against_the_downhill_stop():
    physics = GutterPhysics()
    x, v = 0.0, 0.0
    for _ in range(40):
        x, v = physics.advance(x, v, 20.0)
    assert x == physics.half_length and v == 0.0
    x, v = physics.advance(x, v, 20.0)
    assert x == physics.half_length and v == 0.0


@settings(max_examples=60, deadline=None)
@given(positions, speeds, tilts, tilts)
def test_scalar_and_vector_physics_agree(x, v, tilt, other):
    physics = GutterPhysics(restitution=0.3)
    xs, vs = physics.advance(np.array([x, 0.0]), np.array([v, 0.0]), tilt)
    x1, v1 = physics.advance(x, v, tilt)
    assert xs[0] == pytest.approx(x1, abs=1e-12) and vs[0] == pytest.approx(v1, abs=1e-12)
    many = physics.advance_tilts(x, v, [tilt, other])
    assert many[0] == (x1, v1)
    assert many[1] == physics.advance(x, v, other)


@settings(max_examples=60, deadline=None)
@given(tilts, tilts, st.floats(0.0, 1.0))
def test_grip_tilt_is_between_the_two_angles(human, robot, share):
    tilt = float(Grip(share).tilt(human, robot))
    assert min(human, robot) - 1e-9 <= tilt <= max(human, robot) + 1e-9
    assert float(Grip(0.0).tilt(human, robot)) == robot
    assert float(Grip(1.0).tilt(human, robot)) == human
    assert Grip(share).tilts(human, [robot])[0] == tilt
    assert float(Grip(share).tilt(np.array([human]), np.array([robot]))[0]) == pytest.approx(tilt, abs=1e-12)


@pytest.mark.parametrize(
    "make, bad, words",
    [
        (lambda: GutterPhysics(length=-1.0), -1.0, "gutter length .* must be in \\(0, inf\\]"),
        (lambda: GutterPhysics(friction=float("nan")), float("nan"), "friction"),
        (lambda: GutterPhysics(step=0.0), 0.0, "step duration"),
        (lambda: GutterPhysics(substeps=0), 0, "substeps must be an integer >= 1"),
        (lambda: GutterPhysics(substeps=2.5), 2.5, "substeps must be an integer"),
        (lambda: GutterPhysics(restitution=1.5), 1.5, "restitution of the stops must be in \\[0, 1\\]"),
        (lambda: GutterPhysics(gravity="strong"), "strong", "gravity .* must be a number"),
        (lambda: Grip(human_share=2.0), 2.0, "human share of the grip stiffness must be in \\[0, 1\\]"),
    ],
)
def test_bad_physics_parameters_raise_our_error_naming_the_value(make, bad, words):
    assert_refused_naming(make, bad, words)
