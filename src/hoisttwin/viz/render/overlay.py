"""What is painted over the rendered scene: text, the trace panel, labels and frames.

Text is drawn without a matplotlib call per frame: :class:`Glyphs` rasterises a monospace
font once and blits strings from its cells. :class:`TracePanel` draws the traces once with
matplotlib and caches the pixels; each frame copies them and paints the time cursor, the
markers and the live numbers. :func:`draw_labels` writes the deformation scale and the camera
names into the scene part and frames the inset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hoisttwin.viz.figures import EVENT_COLOUR

if TYPE_CHECKING:
    from collections.abc import Sequence

    from hoisttwin.plant.result import RunResult
    from hoisttwin.viz.render.scene import View

__all__ = ["Glyphs", "TracePanel", "deformation_label", "draw_labels"]

#: Colour of the inset's frame (light grey) and of the border left of the main view (near black).
_INSET_FRAME, _VIEW_BORDER = 235, 20
#: Text on the scene: white on a background darkened to 35 %, legible on any material.
_SCENE_TEXT, _SCENE_BOX = (255, 255, 255), 0.35


# -- text without per-frame matplotlib ----------------------------------------------------------

class Glyphs:
    """A monospace font rasterised once by matplotlib; strings are blitted from its cells.

    Parameters
    ----------
    size_px : float
        Font size, px (1 em).
    weight : str
        Matplotlib font weight, e.g. ``"bold"``.
    """

    def __init__(self, size_px: float, weight: str = "normal") -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.font_manager import FontProperties

        chars = [chr(c) for c in range(32, 127)] + list("−×·≈µ±°")
        font = FontProperties(family="DejaVu Sans Mono", size=size_px * 72.0 / 100.0,
                              weight=weight)
        # DejaVu Sans Mono advances 0.602 em; at 100 dpi 1 em = size_px.
        self.cell_w = int(math.ceil(0.61 * size_px))
        self.cell_h = int(math.ceil(1.35 * size_px)) + 2
        baseline = int(round(0.28 * size_px)) + 1
        fig = Figure(figsize=(self.cell_w * len(chars) / 100.0, self.cell_h / 100.0), dpi=100)
        canvas = FigureCanvasAgg(fig)
        W = self.cell_w * len(chars)
        for i, ch in enumerate(chars):
            fig.text((i * self.cell_w + 1) / W, baseline / self.cell_h, ch, fontproperties=font,
                     color="black", ha="left", va="baseline")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        alpha = 1.0 - rgba[..., 0].astype(np.float32) / 255.0  # black text on white
        self._cells = {ch: alpha[:, i * self.cell_w:(i + 1) * self.cell_w]
                       for i, ch in enumerate(chars)}
        self._blank = np.zeros((self.cell_h, self.cell_w), np.float32)

    def mask(self, text: str) -> np.ndarray:
        """Coverage (0..1) of ``text``, shape (cell_h, cell_w·len(text))."""
        return np.concatenate([self._cells.get(ch, self._blank) for ch in text], axis=1)

    def draw(self, image: np.ndarray, text: str, x: int, y: int,
             color: tuple[int, int, int] = (0, 0, 0), anchor: str = "left",
             box: float | None = None) -> int:
        """Blend ``text`` into ``image`` (H, W, 3, uint8) with its top at row ``y``.

        ``anchor`` "right" puts the text's right end at ``x``; ``box`` darkens (< 1) or
        lightens the rectangle behind the text by that factor first, for legibility.
        Returns the text's width in px.
        """
        a = self.mask(text)
        h, w = a.shape
        if anchor == "right":
            x -= w
        H, W = image.shape[:2]
        x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, W), min(y + h, H)
        if x1 <= x0 or y1 <= y0:
            return w
        a = a[y0 - y:y1 - y, x0 - x:x1 - x, None]
        region = image[y0:y1, x0:x1]
        base = region.astype(np.float32)
        if box is not None:
            base *= box
        region[...] = (base * (1.0 - a) + np.asarray(color, np.float32) * a).astype(np.uint8)
        return w


# -- the side panel -----------------------------------------------------------------------------

@dataclass
class _Trace:
    """One live trace: its values at the frame times and where they land in the panel."""

    label: str
    unit: str
    scale: float
    column: str
    color: tuple[int, int, int]
    ypix: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))


class TracePanel:
    """The trace panel: a static matplotlib plot cached as pixels, and a per-frame overlay.

    Parameters
    ----------
    result : RunResult
        The run; its traces are drawn over the animated window.
    times_s : ndarray
        Frame times, s.
    width, height : int
        Panel size, px.
    title : str
        Headline (case and model).
    """

    #: (axes title, unit, [(column, scale, legend, colour)], format of the live value).
    PLOTS = (
        ("car position error", "mm", [("car_position_error_m", 1e3, "car", "#c0392b")],
         "{:+7.3f}"),
        ("rope tension", "kN", [("rope_tension_car_N", 1e-3, "car", "#1f77b4"),
                                ("rope_tension_cw_N", 1e-3, "cw", "#d9730d")], "{:6.2f}"),
        ("motor torque M + M_bal", "kN·m", [("motor_torque_Nm", 1e-3, "motor", "#2ca02c")],
         "{:+6.2f}"),
    )

    def __init__(self, result: RunResult, times_s: np.ndarray, width: int, height: int,
                 title: str) -> None:
        import matplotlib as mpl
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.width, self.height = width, height
        #: The run's events (brake, power loss, …), shown as lines and as a live caption.
        self.events = tuple(sorted(getattr(result.scenario, "events", ()),
                                   key=lambda ev: ev.time_s))
        s = height / 720.0  # every size below is for a 720 px tall frame
        t = result.time_s
        t0, t1 = float(times_s[0]), float(times_s[-1])
        pad = 0.02 * max(t1 - t0, 1e-9)
        window = (t >= t0 - pad) & (t <= t1 + pad)
        self.groups: list[tuple[list[_Trace], str]] = []
        axes = []
        with mpl.rc_context({"font.size": 10.5 * s, "axes.linewidth": 0.8 * s,
                             "lines.linewidth": 1.3 * s, "xtick.major.size": 3 * s,
                             "ytick.major.size": 3 * s, "xtick.major.width": 0.8 * s,
                             "ytick.major.width": 0.8 * s, "font.family": "DejaVu Sans"}):
            fig = Figure(figsize=(width / 100.0, height / 100.0), dpi=100.0, facecolor="white")
            canvas = FigureCanvasAgg(fig)
            fig.text(0.05, 1 - 14 * s / height, title, fontsize=13 * s, weight="bold",
                     va="top")
            # Fractions of the panel: header (title + time line), bottom margin, gaps.
            header, bottom, gap = 96 * s / height, 46 * s / height, 44 * s / height
            h_ax = (1 - header - bottom - gap * (len(self.PLOTS) - 1)) / len(self.PLOTS)
            for i, (name, unit, series, fmt) in enumerate(self.PLOTS):
                ax = fig.add_axes((0.17, 1 - header - (i + 1) * h_ax - i * gap, 0.78, h_ax))
                traces = []
                for col, scale, legend, colour in series:
                    ax.plot(t[window], scale * result[col][window], color=colour, label=legend)
                    traces.append(_Trace(legend, unit, scale, col, _rgb(colour),
                                         values=scale * np.interp(times_s, t, result[col])))
                ax.set_xlim(t0 - pad, t1 + pad)
                for ev in self.events:  # a dashed line at each event (docs/events.md)
                    ax.axvline(ev.time_s, color=EVENT_COLOUR, ls="--", lw=1.0 * s)
                ax.set_title(f"{name} ({unit})", loc="left", fontsize=10.5 * s, pad=4 * s)
                ax.grid(True, lw=0.5 * s, alpha=0.5)
                ax.margins(y=0.12)
                if i < len(self.PLOTS) - 1:
                    ax.tick_params(labelbottom=False)
                else:
                    ax.set_xlabel("time (s)")
                axes.append(ax)
                self.groups.append((traces, fmt))
            canvas.draw()
        self.background = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        # Pixel boxes (x0, y0, x1, y1, rows from the top) and each trace's pixel per frame.
        self.axes_px: list[tuple[int, int, int, int]] = []
        for ax, (traces, _fmt) in zip(axes, self.groups, strict=True):
            bb = ax.get_window_extent()
            box = (int(round(bb.x0)), int(round(height - bb.y1)), int(round(bb.x1)),
                   int(round(height - bb.y0)))
            self.axes_px.append(box)
            for tr in traces:
                xy = ax.transData.transform(np.column_stack([times_s, tr.values]))
                tr.ypix = np.clip(np.rint(height - xy[:, 1]), box[1], box[3] - 1).astype(int)
                self.xpix = np.clip(np.rint(xy[:, 0]), box[0], box[2] - 1).astype(int)
        self.car_m = np.interp(times_s, t, result["car_position_m"])
        self.speed_m_s = np.interp(times_s, t, result["car_speed_m_s"])
        self.font = Glyphs(15.0 * s)
        self.big = Glyphs(21.0 * s, weight="bold")
        self.header_y = int(round(44 * s))
        self.cursor_w = max(1, int(round(2 * s)))
        self.dot = max(2, int(round(3 * s)))

    def draw(self, out: np.ndarray, k: int, time_s: float) -> None:
        """Paint frame ``k`` of the panel into ``out`` (height, width, 3)."""
        np.copyto(out, self.background)
        x = int(self.xpix[k])
        cw, d = self.cursor_w, self.dot
        for (traces, fmt), (x0, y0, x1, y1) in zip(self.groups, self.axes_px, strict=True):
            out[y0:y1, max(x - cw // 2, x0):min(x + cw - cw // 2, x1)] = (90, 90, 90)
            for tr in traces:
                y = int(tr.ypix[k])
                out[max(y - d, y0):y + d + 1, max(x - d, x0):x + d + 1] = tr.color
            # Live values right-aligned above the axes, in the trace colours (the legend).
            right = x1
            for tr in reversed(traces):
                text = fmt.format(tr.values[k]).replace("-", "−")
                if len(traces) > 1:
                    text = f"  {tr.label} {text.strip()}"
                right -= self.font.draw(out, text, right, y0 - self.font.cell_h - 2,
                                        color=tr.color, anchor="right")
        self.big.draw(out, f"t = {time_s:6.3f} s", int(0.05 * self.width), self.header_y,
                      color=(10, 10, 10))
        # round() + 0.0 turns a -0.001 into "+0.00", not "−0.00".
        car, speed = round(float(self.car_m[k]), 2) + 0.0, round(float(self.speed_m_s[k]), 2) + 0.0
        readout = f"car {car:+6.2f} m, {speed:+5.2f} m/s".replace("-", "−")
        self.font.draw(out, readout, self.axes_px[0][2],
                       self.header_y + self.big.cell_h - self.font.cell_h, color=(60, 60, 60),
                       anchor="right")
        past = [ev for ev in self.events if ev.time_s <= time_s]
        if past:  # the latest event, named under the time line
            ev = past[-1]
            self.font.draw(out, f"{ev.kind.replace('_', ' ')} at {ev.time_s:.2f} s",
                           int(0.05 * self.width), self.header_y + self.big.cell_h + 2,
                           color=_rgb(EVENT_COLOUR))


def _rgb(colour: str) -> tuple[int, int, int]:
    """A matplotlib colour as 8-bit RGB (traces and their markers share it)."""
    from matplotlib.colors import to_rgb

    return tuple(int(round(255 * c)) for c in to_rgb(colour))  # type: ignore[return-value]


# -- labels on the scene ------------------------------------------------------------------------

def deformation_label(exaggerate: float) -> str:
    """The frame's statement of the deformation scale X.

    Parameters
    ----------
    exaggerate : float
        Deformation scale X of :func:`~hoisttwin.viz.render.scene.drawn_coordinates`.

    Returns
    -------
    str
        ``"true scale: deformations ×1"`` or ``"deformations ×X about static equilibrium
        (stator, rope stretch)"``.
    """
    X = float(exaggerate)
    return ("true scale: deformations ×1" if X == 1.0
            else f"deformations ×{X:g} about static equilibrium (stator, rope stretch)")


def draw_labels(scene: np.ndarray, views: Sequence[View], camera: str, inset: str | None,
                font: Glyphs, deformation: str) -> None:
    """Paint the scene part's labels: deformation scale, main camera, inset frame and name.

    Parameters
    ----------
    scene : ndarray, shape (H, W, 3), uint8
        The scene part of the frame, rendered; painted in place.
    views : sequence of View
        Its viewports (:func:`~hoisttwin.viz.render.scene.layout_views`).
    camera : str
        Main camera (its view is the one with labels).
    inset : str or None
        Inset camera, or None.
    font : Glyphs
        Label font.
    deformation : str
        Statement of the deformation scale (:func:`deformation_label`).
    """
    height = scene.shape[0]
    s = height / 720.0  # sizes below are for a 720 px tall frame
    pad = int(round(8 * s))
    b = max(1, int(round(2 * s)))
    main = next(v for v in views if v.camera == camera and v.labels)
    if main.x > 0:  # a border between the shaft strip and the main view
        scene[:, main.x - b:main.x] = _VIEW_BORDER
    font.draw(scene, deformation, main.x + pad, height - font.cell_h - pad, color=_SCENE_TEXT,
              box=_SCENE_BOX)
    font.draw(scene, f"camera {camera}", main.x + pad, pad, color=_SCENE_TEXT, box=_SCENE_BOX)
    for v in views:
        if v.camera == inset:
            x0, y0, x1, y1 = v.x, v.y, v.x + v.width, v.y + v.height
            scene[y0 - b:y0, x0 - b:x1 + b] = _INSET_FRAME
            scene[y1:y1 + b, x0 - b:x1 + b] = _INSET_FRAME
            scene[y0:y1, x0 - b:x0] = _INSET_FRAME
            scene[y0:y1, x1:x1 + b] = _INSET_FRAME
            font.draw(scene, v.camera, x0 + b + 2, y1 - font.cell_h - 2, color=_SCENE_TEXT,
                      box=_SCENE_BOX)
