"""Offscreen pictures of a lift test: the grasp after closing and at the end, side by side in one PNG.

MuJoCo renders through OpenGL; on a machine without a display set
``MUJOCO_GL=egl`` (GPU or Mesa) or ``MUJOCO_GL=osmesa`` (software) before mujoco
is first imported.  PyBullet renders its collision shapes with its software
renderer (TinyRenderer: no OpenGL needed).  Both look at the grasp centre from the
same fixed direction in the world (azimuth 135 degrees, 25 degrees from above).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..synthesis.gripper import ParallelJawGripper

#: picture size of each frame (pixels)
WIDTH, HEIGHT = 480, 360
#: camera azimuth and elevation (degrees) in the world, and its distance in object sizes
AZIMUTH, ELEVATION, DISTANCE = 135.0, -25.0, 3.0


def write_png(images: list[NDArray[np.uint8]], path: str) -> str:
    """Write ``images`` side by side as one PNG at ``path`` (folders made); returns the path."""
    from PIL import Image

    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    Image.fromarray(np.concatenate(images, axis=1)).save(path)
    return path


class Frames:
    """Collects frames of one trial and writes them as one PNG."""

    def __init__(self, model: Any, gripper: ParallelJawGripper, path: str, radius: float) -> None:
        import mujoco

        self._mujoco = mujoco
        self._renderer = mujoco.Renderer(model, HEIGHT, WIDTH)
        self._distance = DISTANCE * max(radius, gripper.max_width)   # the object and the open gripper in view
        self._path = path
        self._images: list[NDArray[np.uint8]] = []

    def capture(self, data: Any, ids: Any) -> None:
        """Render the scene, looking at the grasp centre from a fixed direction in the world."""
        cam = self._mujoco.MjvCamera()
        cam.lookat[:] = data.xpos[ids.hand_body]
        cam.distance = self._distance
        cam.azimuth, cam.elevation = AZIMUTH, ELEVATION
        self._renderer.update_scene(data, camera=cam)
        self._images.append(np.asarray(self._renderer.render(), dtype=np.uint8).copy())

    def save(self, data: Any, ids: Any) -> str:
        """Capture the final frame and write all frames side by side; returns the path."""
        self.capture(data, ids)
        self._renderer.close()
        return write_png(self._images, self._path)


class BulletFrames:
    """Collects frames of one PyBullet trial (TinyRenderer) and writes them as one PNG."""

    def __init__(self, p: Any, cid: int, hand: int, gripper: ParallelJawGripper, path: str, radius: float) -> None:
        self._p, self._cid, self._hand, self._path = p, cid, hand, path
        self._distance = DISTANCE * max(radius, gripper.max_width)
        self._images: list[NDArray[np.uint8]] = []

    def capture(self) -> None:
        """Render the scene, looking at the grasp centre from a fixed direction in the world."""
        p, cid = self._p, self._cid
        target = p.getBasePositionAndOrientation(self._hand, physicsClientId=cid)[0]
        view = p.computeViewMatrixFromYawPitchRoll(target, self._distance, AZIMUTH, ELEVATION, 0.0, 2,
                                                   physicsClientId=cid)
        projection = p.computeProjectionMatrixFOV(45.0, WIDTH / HEIGHT, 0.01 * self._distance,
                                                  10.0 * self._distance, physicsClientId=cid)
        _, _, rgba, _, _ = p.getCameraImage(WIDTH, HEIGHT, view, projection, renderer=p.ER_TINY_RENDERER,
                                            physicsClientId=cid)
        self._images.append(np.reshape(np.asarray(rgba, dtype=np.uint8), (HEIGHT, WIDTH, 4))[..., :3].copy())

    def save(self) -> str:
        """Capture the final frame and write all frames side by side; returns the path."""
        self.capture()
        return write_png(self._images, self._path)
