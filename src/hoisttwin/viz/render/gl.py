"""OpenGL without a display: choose the backend, hold MuJoCo's off-screen framebuffer.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, and PyOpenGL binds its
platform once, when ``OpenGL`` is first imported; a failed backend cannot be retried in the
same process (and a missing libOSMesa makes ``import mujoco`` itself raise). :func:`gl_backend`
therefore tries EGL, then OSMesa, each in a short-lived subprocess, and keeps the first that
renders. No module of the renderer imports ``mujoco`` at import time, and :class:`Offscreen`
creates the GL context of the chosen backend itself instead of relying on
``mujoco.Renderer``'s import-time choice, so rendering works even after the MuJoCo twin has
imported ``mujoco`` without ``MUJOCO_GL`` (e.g. ``simulate`` then ``render_video`` in one
script). See ``docs/rendering.md``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import TYPE_CHECKING, Any

from hoisttwin.params import ParameterError

if TYPE_CHECKING:  # mujoco is imported only after the GL backend is chosen
    import mujoco

__all__ = ["GL_BACKENDS", "GLBackendError", "gl_backend", "Offscreen"]

#: Headless OpenGL backends tried in this order when ``MUJOCO_GL`` is not set.
GL_BACKENDS = ("egl", "osmesa")
#: Backends accepted from ``MUJOCO_GL`` (glfw needs a display).
_ACCEPTED_GL = ("egl", "osmesa", "glfw")
#: Debian packages of each headless backend (docs/rendering.md).
_GL_PACKAGES = {"egl": "libegl1 libgl1-mesa-dri libopengl0", "osmesa": "libosmesa6"}


class GLBackendError(ParameterError):
    """No OpenGL backend can render off-screen on this machine.

    A subclass of :class:`~hoisttwin.params.ParameterError` so that the command line reports
    it as one line with exit code 2, like any other problem the user must fix.
    """


#: Renders one frame of a sphere in a fresh interpreter with the backend in MUJOCO_GL and prints
#: the OpenGL renderer string; the same context classes as :class:`Offscreen`.
_PROBE = """
import os, sys
import numpy as np
import mujoco
backend = os.environ["MUJOCO_GL"]
if backend == "egl":
    from mujoco.egl import GLContext
else:
    from mujoco.osmesa import GLContext
gl = GLContext(32, 32)
gl.make_current()
m = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><light pos="0 0 3"/><geom type="sphere" size="0.5"/></worldbody></mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
con = mujoco.MjrContext(m, 150)
mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
scn, cam = mujoco.MjvScene(m, maxgeom=10), mujoco.MjvCamera()
mujoco.mjv_defaultFreeCamera(m, cam)
mujoco.mjv_updateScene(m, d, mujoco.MjvOption(), None, cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
rect = mujoco.MjrRect(0, 0, 32, 32)
mujoco.mjr_render(rect, scn, con)
rgb = np.zeros((32, 32, 3), np.uint8)
mujoco.mjr_readPixels(rgb, None, rect, con)
from OpenGL import GL
name = GL.glGetString(GL.GL_RENDERER).decode()
con.free()
gl.free()
if int(rgb.max()) == int(rgb.min()):
    sys.exit("rendered a blank image")
print(name)
"""

_chosen_backend: tuple[str, str] | None = None


def _probe(backend: str, timeout_s: float = 60.0) -> tuple[bool, str]:
    """Try ``backend`` in a subprocess: (works, GL renderer name or the error's last line)."""
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        return False, f"no answer within {timeout_s:g} s"
    if proc.returncode == 0:
        return True, proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else "?"
    lines = [ln for ln in (proc.stderr or "").strip().splitlines() if ln.strip()]
    return False, lines[-1].strip() if lines else f"exit code {proc.returncode}"


def gl_backend() -> tuple[str, str]:
    """Choose the OpenGL backend for off-screen rendering: (``MUJOCO_GL`` value, renderer).

    ``MUJOCO_GL`` set by the user is taken as given (egl, osmesa or glfw). Otherwise EGL and
    then OSMesa are tried, each in a subprocess (:data:`GL_BACKENDS`), and the first that
    renders is written to ``os.environ["MUJOCO_GL"]`` (and ``PYOPENGL_PLATFORM``) so that
    anything importing ``mujoco`` or ``OpenGL`` later in this process agrees. The choice is
    cached for the process.

    Returns
    -------
    tuple of str
        Backend name and the OpenGL renderer string (e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``;
        ``"?"`` when the user's ``MUJOCO_GL`` was taken without a probe).

    Raises
    ------
    GLBackendError
        If no backend works, naming what each attempt said and the packages to install.
    """
    global _chosen_backend
    if _chosen_backend is not None:
        return _chosen_backend
    user = os.environ.get("MUJOCO_GL", "").strip().lower()
    bound = _bound_opengl_platform()
    if user:
        if user not in _ACCEPTED_GL:
            raise GLBackendError(f"MUJOCO_GL = {user!r}: expected one of "
                                 f"{', '.join(_ACCEPTED_GL)} for rendering (or leave it unset "
                                 f"to choose automatically)")
        _chosen_backend = (user, "?")
        return _chosen_backend
    if bound is not None and bound not in GL_BACKENDS:
        raise GLBackendError("PyOpenGL was imported before hoisttwin.viz.render chose a backend "
                             f"(PYOPENGL_PLATFORM = {bound!r}); set MUJOCO_GL=egl or "
                             "MUJOCO_GL=osmesa in the environment")
    candidates = (bound,) if bound is not None else GL_BACKENDS
    failures = []
    for backend in candidates:
        ok, info = _probe(backend)
        if ok:
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            _chosen_backend = (backend, info)
            return _chosen_backend
        failures.append(f"{backend}: {info}")
    need = " or ".join(f"'{_GL_PACKAGES[b]}'" for b in candidates)
    raise GLBackendError(f"no OpenGL backend for off-screen rendering ({'; '.join(failures)}); "
                         f"install the Debian packages {need}, or set MUJOCO_GL")


def _bound_opengl_platform() -> str | None:
    """PyOpenGL's platform if ``OpenGL`` is already imported (it cannot change), else None."""
    if "OpenGL" not in sys.modules:
        return None
    return os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()


def _context_class(backend: str) -> Any:
    """The GL context class of MuJoCo's Python bindings for ``backend``."""
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext


class Offscreen:
    """MuJoCo's off-screen framebuffer in a GL context of the chosen backend.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled scene; its ``offwidth``/``offheight`` must hold ``width`` × ``height``.
    width, height : int
        Size of the GL context, px.
    backend : str
        ``MUJOCO_GL`` value chosen by :func:`gl_backend`.

    Raises
    ------
    GLBackendError
        If the context or the off-screen framebuffer cannot be created.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, backend: str) -> None:
        import mujoco

        self.gl = None
        self.con = None
        # MuJoCo's label font: scale 150 at 720 px, in its steps of 50 (50 … 300).
        font_scale = int(min(300, max(50, 50 * round(150 * height / 720 / 50))))
        try:
            self.gl = _context_class(backend)(width, height)
            self.gl.make_current()
            self.con = mujoco.MjrContext(model, font_scale)
        except Exception as exc:  # the driver's own exception types vary
            self.close()
            raise GLBackendError(f"cannot create an off-screen OpenGL context with "
                                 f"MUJOCO_GL={backend}: {exc}") from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        if self.con.currentBuffer != mujoco.mjtFramebuffer.mjFB_OFFSCREEN:
            self.close()
            raise GLBackendError(f"MUJOCO_GL={backend}: the off-screen framebuffer is missing")
        try:
            from OpenGL import GL

            self.renderer = GL.glGetString(GL.GL_RENDERER).decode()
        except Exception:  # only informative
            self.renderer = "?"

    def close(self) -> None:
        """Free the MuJoCo and GL contexts (idempotent)."""
        if self.gl is not None:
            self.gl.make_current()
        if self.con is not None:
            self.con.free()
            self.con = None
        if self.gl is not None:
            self.gl.free()
            self.gl = None
