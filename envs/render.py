"""Rendering through Gymnasium's MuJoCo renderer (``gymnasium.envs.mujoco.mujoco_rendering``):
headless offscreen frames (EGL, falling back to OSMesa) and its interactive window.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported. Where that
variable was not set and there is no display, :func:`select_gl_backend` chooses one the first
time a frame is asked for: it tries EGL (Debian: ``libegl1 libegl-mesa0 libgl1-mesa-dri``) and then
OSMesa (``libosmesa6``), each in a short probe subprocess (so that a failing backend does not
leave this process half-initialized), and sets ``MUJOCO_GL`` (and ``PYOPENGL_PLATFORM``) to the one
that works, which Gymnasium's ``OffScreenViewer`` reads when it creates its GL context.
Without any GL library, asking for a frame raises :class:`RenderError` with a message saying what
to install; nothing else breaks.

:class:`OffscreenRenderer` and :class:`HumanViewer` each own one of Gymnasium's MuJoCo viewers
(``OffScreenViewer``, ``WindowViewer``: those its ``MujocoRenderer`` manages for its envs): the
scene's named cameras, natmo's frame sizes (at most the model's offscreen buffer), no shadows or
reflections, MuJoCo's contact-force arrows and extra arrows (the grasp welds' forces in the
validation video), and errors as :class:`RenderError`.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import warnings

import mujoco
import numpy as np

from natmo.errors import NatmoError

__all__ = [
    "RenderError",
    "select_gl_backend",
    "OffscreenRenderer",
    "HumanViewer",
    "EnvRendering",
    "rendering_available",
]

_PROBE = (
    "import os, sys; os.environ['MUJOCO_GL'] = sys.argv[1]; os.environ['PYOPENGL_PLATFORM'] = sys.argv[1];"
    "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>');"
    "r = mujoco.Renderer(m, 8, 8); d = mujoco.MjData(m); r.update_scene(d); r.render()"
)


class RenderError(NatmoError, RuntimeError):
    """No OpenGL backend can render here (or the viewer cannot open a window)."""


@functools.lru_cache(maxsize=1)
def select_gl_backend() -> str:
    """The OpenGL backend MuJoCo renders with in this process, chosen on first use.

    Returns:
        ``"egl"``, ``"osmesa"``, ``"glfw"``... (the value of ``MUJOCO_GL`` in effect).

    Raises:
        RenderError: No backend works; the message lists what was tried and the Debian packages.
    """
    current = os.environ.get("MUJOCO_GL", "").strip().lower()
    if current or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return current or "glfw"
    errors = []
    for backend in ("egl", "osmesa"):
        try:
            res = subprocess.run(
                [sys.executable, "-c", _PROBE, backend], capture_output=True, text=True, timeout=60, check=False
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            errors.append(f"{backend}: {exc}")
            continue
        if res.returncode == 0:
            os.environ["MUJOCO_GL"] = backend
            os.environ["PYOPENGL_PLATFORM"] = backend
            return backend
        last = (res.stderr.strip().splitlines() or ["failed"])[-1]
        errors.append(f"{backend}: {last}")
    raise RenderError(
        "no headless OpenGL backend works here (" + "; ".join(errors) + "). Install Debian's "
        "libegl1 libegl-mesa0 libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa), or set MUJOCO_GL"
    )


def rendering_available() -> tuple[bool, str]:
    """Whether offscreen frames can be rendered here, and the backend or the reason why not."""
    try:
        return True, select_gl_backend()
    except RenderError as exc:
        return False, str(exc)


def _gymnasium_viewer(mode: str, *args, **kwargs):
    """Gymnasium's ``OffScreenViewer`` (``mode="rgb_array"``) or ``WindowViewer`` (``"human"``), made
    with these arguments (the module is imported on first use: it loads GLFW)."""
    try:
        from gymnasium.envs.mujoco.mujoco_rendering import OffScreenViewer, WindowViewer
    except ImportError as exc:
        raise RenderError(f"cannot import Gymnasium's MuJoCo renderer: {exc}") from exc
    return (WindowViewer if mode == "human" else OffScreenViewer)(*args, **kwargs)


def _camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    if not isinstance(camera, str):
        return int(camera)
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
        raise RenderError(f"unknown camera {camera!r}; the scene has {names}")
    return cam


def _arrow_marker(start, end, rgba) -> dict:
    """Gymnasium marker parameters of an arrow from ``start`` to ``end`` (MuJoCo's connector geometry)."""
    g = mujoco.MjvGeom()
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9), np.zeros(4, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.012, np.asarray(start, float), np.asarray(end, float))
    return {
        "type": mujoco.mjtGeom.mjGEOM_ARROW,
        "size": np.array(g.size),
        "pos": np.array(g.pos),
        "mat": np.array(g.mat).ravel(),
        "rgba": np.asarray(rgba, np.float32),
    }


class OffscreenRenderer:
    """RGB frames of a model from one of its cameras, headless (Gymnasium's ``OffScreenViewer``).

    Args:
        model: The compiled MuJoCo model.
        data: The simulation state it draws.
        width, height: Frame size [pixels] (at most the model's offscreen buffer, 1280 x 960 in natmo scenes).
        camera: Camera name or id.
        contact_forces: Draw MuJoCo's contact points and contact-force arrows (length:
            ``model.vis.map.force`` m/N).

    Raises:
        RenderError: No GL backend, an unknown camera, or a frame larger than the offscreen buffer.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        width: int = 640,
        height: int = 480,
        camera: str | int = "side",
        contact_forces: bool = False,
    ):
        select_gl_backend()
        cam = _camera_id(model, camera)
        buf = model.vis.global_
        if width > buf.offwidth or height > buf.offheight:
            raise RenderError(f"frame {width}x{height} larger than the offscreen buffer {buf.offwidth}x{buf.offheight}")
        flags = {}
        if contact_forces:
            flags = {mujoco.mjtVisFlag.mjVIS_CONTACTFORCE: True, mujoco.mjtVisFlag.mjVIS_CONTACTPOINT: True}
        self._camera = cam
        self._viewer = None
        try:  # the viewer creates its GL context now, errors included
            viewer = _gymnasium_viewer("rgb_array", model, data, width, height, max_geom=10000, visual_options=flags)
        except RenderError:
            raise
        except Exception as exc:  # GL errors surface as ImportError/RuntimeError/mujoco.FatalError
            backend = os.environ.get("MUJOCO_GL")
            raise RenderError(f"cannot create an offscreen renderer (MUJOCO_GL={backend}): {exc}") from exc
        viewer.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        viewer.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._viewer = viewer

    def render(self, *, arrows=()) -> np.ndarray:
        """The current frame, ``uint8`` array of shape ``(height, width, 3)``.

        Args:
            arrows: Extra arrows to draw, each ``(start, end, rgba)`` in world coordinates [m]
                (e.g. the grasp welds' forces, which MuJoCo's contact-force view does not show).
        """
        if self._viewer is None:
            raise RenderError("this renderer is closed")
        for start, end, rgba in arrows:
            self._viewer.add_marker(**_arrow_marker(start, end, rgba))
        return np.ascontiguousarray(self._viewer.render("rgb_array", camera_id=self._camera))

    def close(self) -> None:
        """Free the GL context."""
        viewer, self._viewer = getattr(self, "_viewer", None), None
        if viewer is not None:
            viewer.close()


class HumanViewer:
    """Gymnasium's MuJoCo window (its ``WindowViewer``, as in ``MujocoRenderer``'s ``"human"`` mode),
    drawn after each step.

    Raises:
        RenderError: The window cannot open (no display).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
            raise RenderError('render_mode="human" needs a display (DISPLAY is unset); use render_mode="rgb_array"')
        self._viewer = None
        try:  # a free camera the mouse moves
            self._viewer = _gymnasium_viewer("human", model, data)
        except RenderError:
            raise
        except Exception as exc:
            raise RenderError(f"cannot open MuJoCo's window: {exc}") from exc

    def sync(self) -> None:
        """Show the current state."""
        if self._viewer is not None:
            self._viewer.render()

    def close(self) -> None:
        """Close the window."""
        viewer, self._viewer = getattr(self, "_viewer", None), None
        if viewer is not None:
            viewer.close()


class EnvRendering:
    """What an environment's ``render()`` draws in its render mode, made on first use.

    ``"rgb_array"``: frames of an :class:`OffscreenRenderer`; ``"human"``: a :class:`HumanViewer`
    synced at each call or, where it cannot open (no display), one ``RuntimeWarning`` and no window;
    ``None``: nothing.

    Args:
        model, data: The scene and the state it draws.
        mode: ``None``, ``"rgb_array"`` or ``"human"``.
        width, height, camera: Of the ``rgb_array`` frames.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, mode: str | None, *, width, height, camera):
        self.model, self.data, self.mode = model, data, mode
        self.width, self.height, self.camera = width, height, camera
        self._renderer: OffscreenRenderer | None = None
        self._viewer: HumanViewer | None = None
        self._viewer_failed = False

    def render(self) -> np.ndarray | None:
        """The current frame (``"rgb_array"``), else None (``"human"``: the window shows the state)."""
        if self.mode == "rgb_array":
            if self._renderer is None:
                self._renderer = OffscreenRenderer(
                    self.model, self.data, width=self.width, height=self.height, camera=self.camera
                )
            return self._renderer.render()
        if self.mode == "human":
            if self._viewer is None and not self._viewer_failed:
                try:
                    self._viewer = HumanViewer(self.model, self.data)
                except RenderError as exc:  # degrade to a message, never crash the run
                    self._viewer_failed = True
                    warnings.warn(f"natmo: no human rendering: {exc}", RuntimeWarning, stacklevel=3)
            if self._viewer is not None:
                self._viewer.sync()
        return None

    def close(self) -> None:
        """Free the renderer and close the window (a later :meth:`render` opens new ones)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
