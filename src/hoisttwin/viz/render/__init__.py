"""Off-screen animations of a run: the MuJoCo scene beside live traces, written as MP4.

The run is simulated (or read back) first; rendering never steps the physics. Each frame sets
the scene's joints from the run, renders the cameras into MuJoCo's off-screen framebuffer and
paints a panel of traces beside it (``docs/rendering.md``). The modules:

* :mod:`~hoisttwin.viz.render.settings` — defaults and checks of the options (no heavy imports:
  the command line's parser reads them);
* :mod:`~hoisttwin.viz.render.gl` — choosing the OpenGL backend, the off-screen framebuffer;
* :mod:`~hoisttwin.viz.render.scene` — the scene model, its viewports, the drawn coordinates
  and their deformation scale;
* :mod:`~hoisttwin.viz.render.overlay` — text, the trace panel and the labels;
* :mod:`~hoisttwin.viz.render.video` — the frame loop, the MP4 file and its report.

The names below are imported from their modules on first use, so that importing this package
(or its ``settings``) costs no numpy, matplotlib or MuJoCo, and MuJoCo is never imported
before :func:`gl_backend` has chosen ``MUJOCO_GL``.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

#: Public name -> submodule that defines it.
_API = {
    "GL_BACKENDS": "gl",
    "GLBackendError": "gl",
    "gl_backend": "gl",
    "CAMERAS": "settings",
    "DEFAULT_FPS": "settings",
    "DEFAULT_SIZE": "settings",
    "DEFAULT_CAMERA": "settings",
    "DEFAULT_INSET": "settings",
    "drawn_coordinates": "scene",
    "static_deformation": "scene",
    "scene_spec": "scene",
    "Animation": "video",
    "RenderReport": "video",
    "render_video": "video",
    "benchmark_render": "video",
}

__all__ = [*_API]


def __getattr__(name: str) -> Any:
    """Import a public name from its submodule on first use (PEP 562)."""
    if name in _API:
        value = getattr(import_module(f"{__name__}.{_API[name]}"), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's names, including the public ones not imported yet."""
    return sorted({*globals(), *_API})
