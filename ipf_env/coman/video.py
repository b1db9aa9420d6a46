"""Headless MP4 rendering of a COMAN run (``MUJOCO_GL=egl``): a camera following the robot
and an arrow for the push."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from ipf_env.core.pushes import force_at  # noqa: E402

#: Scale of the push arrow, m per N.
ARROW_SCALE = 0.003


def make_camera(distance: float = 2.0, azimuth: float = 150.0, elevation: float = -12.0) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = distance
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


def add_push_arrow(scene: mujoco.MjvScene, origin: np.ndarray, force: np.ndarray) -> None:
    """Draw the push as a red arrow ending at ``origin`` (the pelvis)."""
    if not np.any(force) or scene.ngeom >= scene.maxgeom:
        return
    start = origin - ARROW_SCALE * force
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                        np.array([1.0, 0.1, 0.1, 1.0], dtype=np.float32))
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.02, start, origin)
    scene.ngeom += 1


def render_frame(renderer: mujoco.Renderer, sim, camera: mujoco.MjvCamera) -> np.ndarray:
    d = sim.data
    root = sim.ix.root_body
    camera.lookat[:] = d.subtree_com[root]
    renderer.update_scene(d, camera)
    add_push_arrow(renderer.scene, d.xpos[root].copy(), force_at(sim.pushes, sim.time))
    return renderer.render()


class VideoWriter:
    """Captures frames at ``fps`` (simulation time) while the simulation runs, then writes MP4."""

    def __init__(self, sim, path: str, fps: int = 30, width: int = 640, height: int = 480) -> None:
        import imageio.v2 as imageio

        self.sim = sim
        self.fps = fps
        self.renderer = mujoco.Renderer(sim.model, height=height, width=width)
        self.camera = make_camera()
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=1)
        self.next_time = 0.0
        self.frames = 0

    def maybe_capture(self, sim) -> None:
        if sim.time + 1e-9 >= self.next_time:
            self.writer.append_data(render_frame(self.renderer, sim, self.camera))
            self.frames += 1
            self.next_time += 1.0 / self.fps

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()
