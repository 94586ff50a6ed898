"""Defaults and checks of the render options, without numpy, matplotlib or MuJoCo.

The command line builds its ``render`` parser from these defaults and checks the options
before it simulates anything, so this module imports only the standard library and
:mod:`hoisttwin.params` (for :class:`~hoisttwin.params.ParameterError`): ``hoisttwin --help``
must not pay for the heavy imports of the renderer.
"""

from __future__ import annotations

import math

from hoisttwin.params import ParameterError

__all__ = ["CAMERAS", "DEFAULT_CAMERA", "DEFAULT_INSET", "DEFAULT_FPS", "DEFAULT_SIZE",
           "check_scalars", "check_size"]

#: Cameras by name. ``car`` is added to the car body by
#: :func:`hoisttwin.plant.scene.place_scene`; the others are in ``models/scene.xml``.
CAMERAS = {
    "car": "rides with the car: car, its rope, landings and height marks passing by",
    "follow_car": "fixed at mid-shaft, turns to keep the car in view",
    "overview": "the whole shaft from the machine to the pit",
    "machine": "close-up of the machine: sheave, its index spoke, stator tilt mark, ropes",
}
DEFAULT_CAMERA = "car"
#: Picture-in-picture camera in the top-right corner of the scene view ("none": off).
DEFAULT_INSET = "machine"
DEFAULT_FPS = 30.0
DEFAULT_SIZE = (1280, 720)


def check_scalars(fps: float, exaggerate: float, stills: int = 0) -> None:
    """Refuse a frame rate, deformation scale or number of stills out of range.

    Parameters
    ----------
    fps : float
        Frames per second, 0 < fps ≤ 240.
    exaggerate : float
        Deformation scale X, > 0.
    stills : int
        Stills to save, a whole number 0…100.

    Raises
    ------
    ParameterError
        Naming the value and the range.
    """
    if not (math.isfinite(fps) and 0.0 < fps <= 240.0):
        raise ParameterError(f"fps = {fps!r}: expected 0 < fps ≤ 240")
    if not (math.isfinite(exaggerate) and exaggerate > 0.0):
        raise ParameterError(f"exaggerate = {exaggerate!r}: expected a number > 0")
    if isinstance(stills, bool) or not isinstance(stills, int) or not 0 <= stills <= 100:
        raise ParameterError(f"stills = {stills!r}: expected a whole number 0…100")


def check_size(size: tuple[int, int]) -> tuple[int, int]:
    """Check a frame size: even width 320…3840 and even height 180…2160 px.

    Even, because H.264 with 4:2:0 chroma subsampling needs even dimensions.

    Parameters
    ----------
    size : tuple of int
        (width, height), px.

    Returns
    -------
    tuple of int
        (width, height) as ``int``.

    Raises
    ------
    ParameterError
        Naming the size and the ranges.
    """
    w, h = (int(v) for v in size)
    if not (320 <= w <= 3840 and 180 <= h <= 2160 and w % 2 == 0 and h % 2 == 0):
        raise ParameterError(f"size = {w}x{h}: expected even width 320…3840 and even height "
                             f"180…2160 px")
    return w, h
