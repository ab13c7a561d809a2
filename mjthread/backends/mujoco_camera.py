"""Offscreen EGL renders of the top-down camera: masks of the thread for the CNN, RGB frames for people.

The camera is orthographic and covers exactly the field, so pixel (i, j) of an S x S image
lies in grid cell (i * R // S, j * R // S) of an R x R grid. A mask is rendered at
`scale` pixels per grid cell as a segmentation image (which object each pixel shows) and
any-pooled down to R x R: a cell is 1 iff some pixel in it shows the thread.

What the camera sees of the thread (`view`, one of `CAMERA_VIEWS`):

* "beads": its vertices, drawn as spheres just large enough that each covers at least one
  pixel centre (radius 0.75 pixel), so none ever vanishes. They are the cable's contact
  bodies; the mask marks the cells that hold a vertex, as the direct raster does (IoU about
  0.95 at scale 8).
* "thread": the continuous cable at its radius, as a camera on a real table sees a thread.
  Its mask also covers the cells the thread crosses between vertices, so it holds about 1.3
  times as many cells as the raster (IoU about 0.7).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from mjthread.backends.mujoco_scene import CAMERA_VIEWS, Scene
BEAD_PIXELS = 0.75
"""Radius of a rendered vertex in mask pixels: above half a pixel's diagonal (0.707)."""
_FLEX = int(mujoco.mjtObj.mjOBJ_FLEX)
_GRIPPER_GROUP = 3


def rendering_problem() -> str | None:
    """Why offscreen rendering does not work here, or None when it does."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 8, 8) as renderer:
            renderer.render()
    except Exception as exc:  # any failure of the GL stack means the same thing to the caller
        return (f"offscreen rendering failed ({type(exc).__name__}: {exc}); install EGL "
                "(Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri) and set MUJOCO_GL=egl")
    return None


class Camera:
    """Renders states of one scene; each image size gets its own renderer (an EGL context), made on first use."""

    def __init__(self, scene: Scene, *, view: str = "beads", scale: int = 8):
        if view not in CAMERA_VIEWS:
            raise ValueError(f"camera must be one of {', '.join(CAMERA_VIEWS)}, got {view!r}")
        self.scene, self.view, self.scale = scene, view, scale
        self._views: dict[tuple[str, int], tuple[mujoco.MjModel, mujoco.MjData, mujoco.Renderer]] = {}

    def masks(self, positions: np.ndarray, resolution: int) -> np.ndarray:
        """Camera masks of vertex positions (B, n, 3): -> (B, R, R) uint8 in {0, 1}."""
        size = resolution * self.scale
        view = self._view("mask", size)
        option = self._mask_option()
        out = np.empty((len(positions), resolution, resolution), dtype=np.uint8)
        for b, pos in enumerate(positions):
            renderer = self._pose(view, pos, option)
            shows_thread = renderer.render()[..., 1] == _FLEX
            out[b] = shows_thread.reshape(resolution, self.scale, resolution, self.scale).any(axis=(1, 3))
        return out

    def frames(self, positions: np.ndarray, *, size: int = 256, gripper: np.ndarray | None = None) -> np.ndarray:
        """RGB images of vertex positions (B, n, 3), optionally with the gripper at (B, 3): -> (B, size, size, 3) uint8."""
        view = self._view("rgb", size)
        option = mujoco.MjvOption()
        option.geomgroup[_GRIPPER_GROUP] = gripper is not None
        out = np.empty((len(positions), size, size, 3), dtype=np.uint8)
        for b, pos in enumerate(positions):
            if gripper is not None:
                view[1].mocap_pos[self.scene.gripper] = gripper[b]
            out[b] = self._pose(view, pos, option).render()
        return out

    def close(self) -> None:
        """Free the EGL contexts."""
        for _, _, renderer in self._views.values():
            renderer.close()
        self._views.clear()

    def _pose(self, view, positions: np.ndarray, option: mujoco.MjvOption) -> mujoco.Renderer:
        """Put the vertices at positions (n, 3), compute what the renderer reads, update its scene."""
        model, data, renderer = view
        data.qpos[self.scene.vertex_qpos] = self.scene.qpos(positions)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        mujoco.mj_flex(model, data)
        renderer.update_scene(data, camera=self.scene.camera, scene_option=option)
        return renderer

    def _mask_option(self) -> mujoco.MjvOption:
        option = mujoco.MjvOption()
        option.geomgroup[:] = 0  # the thread only: no table, rim or gripper
        flags = mujoco.mjtVisFlag
        option.flags[flags.mjVIS_FLEXVERT] = True  # with the skin: a chain of capsules, ends included
        if self.view == "beads":
            option.flags[flags.mjVIS_FLEXEDGE] = False
            option.flags[flags.mjVIS_FLEXSKIN] = False
        return option

    def _view(self, kind: str, size: int):
        limit = self.scene.model.vis.global_.offwidth
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 0 < size <= limit:
            raise ValueError(f"image size must be an integer in 1..{limit} pixels, got {size!r}")
        if (kind, size) not in self._views:
            model = self.scene.model
            if kind == "mask" and self.view == "beads":
                model = copy.copy(model)
                model.flex_radius[:] = BEAD_PIXELS * 2.0 / size  # the camera covers 2 field units
            try:
                renderer = mujoco.Renderer(model, size, size)
            except Exception as exc:
                raise RuntimeError(
                    f"cannot render offscreen ({type(exc).__name__}: {exc}). Install EGL (Debian/Ubuntu: "
                    "apt-get install libegl1 libgl1-mesa-dri), set MUJOCO_GL=egl before importing mujoco, "
                    "or use make_backend('mujoco', observation='raster')"
                ) from None
            if kind == "mask":
                renderer.enable_segmentation_rendering()
            self._views[kind, size] = (model, mujoco.MjData(model), renderer)
        return self._views[kind, size]
