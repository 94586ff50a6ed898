"""Render ``models/scene.png``: a picture of the thesis scene for ``models/README.md``.

Usage::

    .venv/bin/python tools/render_scene_picture.py [--out models/scene.png] [--size 640x480]

The picture is made with the project's own renderer (:mod:`hoisttwin.viz.render`), from the
scene that the twin compiles for the thesis machine (``build_spec(scene=True)``, placed by
:func:`hoisttwin.plant.scene.place_scene`), in three views: the whole shaft from the
``overview`` camera at the left, the machine close-up (camera ``machine``) at the top right,
and the car passing the counterweight (camera ``car``) at the bottom right. The car stands
at mid-travel, so car and counterweight meet; the machine is undeformed (q1 = q2 = 0, no
rope stretch). Rerun it after changing ``models/scene.xml`` or ``models/hoist.xml`` and note
the change in ``models/CHANGELOG.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

from hoisttwin.files import write_atomic
from hoisttwin.params import thesis_params
from hoisttwin.viz.render.gl import gl_backend
from hoisttwin.viz.render.scene import ROPE_WIDTH_M, SceneRenderer, View, scene_spec
from hoisttwin.viz.render.settings import check_size

MODELS = Path(__file__).resolve().parents[1] / "models"
#: Width of the whole-shaft view as a fraction of the picture (200 px of 640).
OVERVIEW_FRACTION = 0.3125
#: Gap between the views, px, and its grey level (as the renderer's view border).
GAP_PX, GAP_GREY = 2, 20


def views(width: int, height: int) -> list[View]:
    """Overview at the left; machine above the car camera at the right (labels: car only)."""
    ow = 2 * int(round(OVERVIEW_FRACTION * width / 2))
    x, rw = ow + GAP_PX, width - ow - GAP_PX
    top_h = (height - GAP_PX) // 2
    return [View("overview", 0, 0, ow, height, ROPE_WIDTH_M["overview"], False),
            View("machine", x, 0, rw, top_h, ROPE_WIDTH_M["machine"], False),
            View("car", x, top_h + GAP_PX, rw, height - top_h - GAP_PX, ROPE_WIDTH_M["car"],
                 True)]


def main() -> int:
    """Render the picture and write it; print its path and size."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=MODELS / "scene.png", help="PNG to write")
    ap.add_argument("--size", default="640x480", metavar="WxH", help="picture size, px")
    args = ap.parse_args()
    w, h = check_size(tuple(int(v) for v in args.size.lower().split("x")))
    params = thesis_params()
    # Rigid motion to mid-travel: q4 = q5 = r·q3 (docs/model.md §1; q5 is positive down, so
    # the counterweight is as far up from the pit as the car is down from the top landing).
    r = params.machine.sheave_radius_m
    q3 = -0.5 * params.rope.travel_m / r
    q = np.array([0.0, 0.0, q3, r * q3, r * q3])
    backend, _renderer = gl_backend()
    model = scene_spec(params, 0.0, (w, h)).compile()
    layout = views(w, h)
    scene = SceneRenderer(model, layout, w, h, backend)
    try:
        image = scene.render(q)
    finally:
        scene.close()
    # The gaps are outside every viewport: paint them rather than keep whatever GL left there.
    overview, machine = layout[0], layout[1]
    image[:, overview.width:overview.width + GAP_PX] = GAP_GREY
    image[machine.height:machine.height + GAP_PX, machine.x:] = GAP_GREY
    # optimize: the picture is mostly flat colour; zlib's best effort keeps it small in git.
    write_atomic(args.out, lambda fh: Image.fromarray(image).save(fh, format="PNG",
                                                                  optimize=True), binary=True)
    print(f"{args.out} ({w}x{h}, {args.out.stat().st_size / 1024:.0f} kB, "
          f"MUJOCO_GL={backend})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
