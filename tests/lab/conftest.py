"""Shared fixtures of the simulated lab's tests: MuJoCo rendering offscreen (``MUJOCO_GL=egl``),
the scene of puzzle two written once. Without MuJoCo (the ``lab`` extra) or an offscreen GL the
tests say so and skip, except where HRCOPT_REQUIRE_MUJOCO=1 (CI), where they fail."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("cv2", reason="the simulated lab's perception needs OpenCV: pip install -e '.[robot]'")


def _mujoco_unavailable() -> str | None:
    """Why MuJoCo cannot render here, or None."""
    try:
        import mujoco
    except ImportError as exc:
        return f"the simulated lab needs MuJoCo: pip install -e '.[lab]' ({exc})"
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        mujoco.Renderer(model, 16, 16).close()
    except Exception as exc:  # noqa: BLE001 (the GL platform's own error)
        return f"MuJoCo cannot render offscreen with MUJOCO_GL={os.environ['MUJOCO_GL']}: {exc}"
    return None


@pytest.fixture(scope="session", autouse=True)
def mujoco_renders():
    reason = _mujoco_unavailable()
    if reason is not None:
        if os.environ.get("HRCOPT_REQUIRE_MUJOCO") == "1":
            pytest.fail(f"HRCOPT_REQUIRE_MUJOCO=1 but {reason}")
        pytest.skip(reason)


@pytest.fixture(scope="session")
def puzzles():
    from hrcopt.study.puzzles import load_puzzles

    return load_puzzles()


@pytest.fixture(scope="session")
def scene_of_puzzle_two(tmp_path_factory, puzzles):
    """The scene folder of puzzle two: scene.xml, its textures, the cameras' calibration files."""
    from hrcopt.lab.scene import write_scene
    from hrcopt.robot.board import BoardLayout

    return write_scene(BoardLayout.from_puzzle(puzzles["puzzle-2"]), tmp_path_factory.mktemp("lab") / "puzzle-2")



@pytest.fixture(scope="session")
def visible_bodies():
    """What a camera of a scene shows: the names of the bodies whose geoms it renders (MuJoCo's
    segmentation render; a geom of the world body under its own name: table, sheet, robot:head)."""
    import mujoco
    import numpy as np

    renderers: dict[int, tuple[object, object]] = {}  # one per scene's model, kept with it

    def shown(simulation, camera: str = "robot") -> set[str]:
        model = simulation.model
        if id(model) not in renderers:
            renderers[id(model)] = (model, mujoco.Renderer(model, 240, 320))
            renderers[id(model)][1].enable_segmentation_rendering()
        renderer = renderers[id(model)][1]
        renderer.update_scene(simulation.data, model.camera(camera).id)
        seg = renderer.render()
        geoms = {int(g) for g in np.unique(seg[:, :, 0][seg[:, :, 1] == mujoco.mjtObj.mjOBJ_GEOM])}
        return {model.geom(g).name if model.geom_bodyid[g] == 0 else model.body(model.geom_bodyid[g]).name for g in geoms}

    yield shown
    for _, renderer in renderers.values():
        renderer.close()
