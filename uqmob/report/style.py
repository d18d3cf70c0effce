"""One look for every figure of the report and of ``uqmob compare``: sizes, fonts, colours, files.

Figures are sized for print: :data:`PAGE_WIDTH_IN` is a two-column figure's width (7 in), and
the fonts (8 pt text, 7 pt ticks, 6.5 pt legends) read at that width, or at a column's width
(3.5 in) when a two-panel figure is shrunk to one column. Colours are the Okabe-Ito palette,
which stays distinct for the common colour-vision deficiencies and, with the line styles of
:data:`LINESTYLES`, in grey-scale print. Every figure is saved as a PNG at :data:`DPI` and as
a PDF (vector).

Examples
--------
>>> with context():
...     fig = new_figure(PAGE_WIDTH_IN, 2.0)
...     ax = fig.subplots()
...     _ = ax.plot([0, 1], [0, 1], color=colour(1))
>>> colour(1), fig.dpi >= 100
('#D55E00', True)
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib as mpl
import matplotlib.colors
import matplotlib.image
import numpy as np
from cycler import cycler
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox

from uqmob.store import atomic_write

#: Okabe & Ito's colour-blind-safe palette (blue, vermillion, bluish green, reddish purple,
#: orange, sky blue, yellow, black): the order keeps the first colours far apart.
OKABE_ITO = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
#: Line styles cycled with the colours, so curves stay apart in grey-scale print.
LINESTYLES = ("-", "--", "-.", ":")
#: Width of a two-column (page-wide) figure, and of one column, in inches.
PAGE_WIDTH_IN = 7.0
COLUMN_WIDTH_IN = 3.5
#: Resolution of the PNG files (dots per inch).
DPI = 200  # the print minimum the figures are held to; 300 cost 2.25x the pixels to encode
#: The files every figure is written as.
FORMATS = ("png", "pdf")
#: Most panels on one page of a figure with one panel per output; more outputs get more pages.
PANELS_PER_PAGE = 6
#: Grey of reference lines (a mean path, the runs behind a statistic).
GREY = "0.35"

RC: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 8.0,
    "axes.titlesize": 8.0,
    "axes.labelsize": 8.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "legend.fontsize": 6.5,
    "legend.framealpha": 0.85,
    "legend.borderpad": 0.3,
    "legend.handlelength": 2.2,
    "figure.titlesize": 9.0,
    "lines.linewidth": 1.2,
    "lines.markersize": 3.5,
    "axes.linewidth": 0.7,
    "axes.prop_cycle": cycler(color=list(OKABE_ITO)),
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "savefig.dpi": DPI,
}


def colour(i: int) -> str:
    """The ``i``-th colour of the palette (cycling)."""
    return OKABE_ITO[i % len(OKABE_ITO)]


def linestyle(i: int) -> str:
    """The ``i``-th line style (cycling)."""
    return LINESTYLES[i % len(LINESTYLES)]


@contextmanager
def context() -> Iterator[None]:
    """Draw inside this: matplotlib reads its settings when a figure or artist is made."""
    with mpl.rc_context(RC):  # type: ignore[arg-type]
        yield


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure with constrained layout on an Agg canvas (no pyplot, no display, no global state)."""
    fig = Figure(figsize=(width_in, height_in), layout="constrained", dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


#: Blank margin around a figure's content in its files, in inches.
PAD_IN = 0.03


#: The figures :func:`save` was given inside :func:`deferred_saves`, written when it ends.
_pending: list[tuple[Figure, Path]] | None = None


def save(fig: Figure, png: Path) -> Path:
    """Write ``fig`` as ``png`` (at :data:`DPI`) and as the same name with ``.pdf``; return ``png``.

    Inside :func:`deferred_saves` the files are written when it ends.

    Both files hold the figure's content cropped to it (a margin of :data:`PAD_IN`), as
    ``savefig(bbox_inches="tight")`` would, but laid out and drawn fewer times: ``savefig`` draws
    the figure twice per format (once to lay it out and find its content, once to render), and text
    layout is most of a figure's drawing time. Here the figure is drawn once on its Agg canvas at
    :data:`DPI` (laying it out), the PNG is that picture cropped to the content, and the layout is
    then fixed so that the PDF is one more drawing of the same layout.
    """
    png.parent.mkdir(parents=True, exist_ok=True)
    if _pending is not None:
        _pending.append((fig, png))
        return png
    _write(fig, png)
    return png


@contextmanager
def deferred_saves() -> Iterator[None]:
    """Write the figures saved inside at its end, split over two processes where there are two CPUs.

    Drawing is most of a report's figure time and each figure is drawn on its own, so two
    processes (the second forked from this one, so no figure is pickled) take about half the
    time. One CPU, one figure, or no ``os.fork`` (not Linux): in this process, in order. A child
    that fails leaves its figures to this process, which then raises what went wrong. Nested
    uses write at the outermost end.
    """
    global _pending
    if _pending is not None:  # nested: the outer one writes
        yield
        return
    _pending = []
    try:
        yield
        jobs = _pending
    finally:
        _pending = None
    _write_all(jobs)


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return 1


def _write_all(jobs: list[tuple[Figure, Path]]) -> None:
    if len(jobs) < 2 or _cpus() < 2 or sys.platform != "linux":
        for fig, png in jobs:
            _write(fig, png)
        return
    # the two halves about equal in drawing: by panels, largest first, each to the lighter half
    halves: tuple[list[tuple[Figure, Path]], list[tuple[Figure, Path]]] = ([], [])
    load = [0, 0]
    for job in sorted(jobs, key=lambda j: -len(j[0].axes)):
        k = int(load[1] < load[0])
        halves[k].append(job)
        load[k] += max(len(job[0].axes), 1)
    sys.stdout.flush()
    sys.stderr.flush()
    with warnings.catch_warnings():  # Python >= 3.12 warns on fork with threads: the child draws only
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the child: its half, then out without running the parent's exit handlers
        status = 1
        try:
            for fig, png in halves[1]:
                _write(fig, png)
            status = 0
        finally:
            os._exit(status)
    try:
        for fig, png in halves[0]:
            _write(fig, png)
    finally:
        _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:  # write them here, raising whatever failed there
        for fig, png in halves[1]:
            _write(fig, png)


def _write(fig: Figure, png: Path) -> None:
    """:func:`save`'s drawing and files (see there)."""
    with context():
        canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
        fig.set_dpi(DPI)
        canvas.draw()  # the layout engine runs here, once
        bbox = fig.get_tightbbox(canvas.get_renderer()).padded(PAD_IN)
        fig.set_layout_engine(None)  # laid out: the PDF reuses it
        background = np.asarray(mpl.colors.to_rgba(fig.get_facecolor(), 1.0)) * 255
        pixels = _crop(np.asarray(canvas.buffer_rgba()), bbox, fig.bbox.height, background.round())
        for fmt in FORMATS:

            def draw(tmp: Path, fmt: str = fmt) -> None:
                if fmt == "png" and pixels is not None:
                    mpl.image.imsave(tmp, pixels, format="png", dpi=DPI)
                else:  # content outside the canvas (or another format): render the box itself
                    fig.savefig(tmp, format=fmt, dpi=DPI, bbox_inches=bbox)

            atomic_write(png.with_suffix(f".{fmt}"), draw)


def _crop(rgba: np.ndarray, bbox: Bbox, height_px: float, background: np.ndarray) -> np.ndarray | None:
    """The pixels of ``rgba`` (a canvas of ``height_px`` rows at :data:`DPI`) inside ``bbox``
    (inches, from the bottom left), sized as ``savefig(bbox_inches=bbox)`` sizes its image; where
    only the blank margin (:data:`PAD_IN`) reaches beyond the canvas, that part is ``background``
    (RGBA bytes); ``None`` when content does."""
    x0, y0 = bbox.x0 * DPI, bbox.y0 * DPI
    width, height = int(bbox.width * DPI), int(bbox.height * DPI)
    left, top = round(x0), round(height_px - y0) - height  # rows count from the top
    rows, cols = rgba.shape[:2]
    margin = int(PAD_IN * DPI)
    if min(left, top, cols - (left + width), rows - (top + height)) < -margin:
        return None
    out = np.empty((height, width, 4), dtype=rgba.dtype)
    out[...] = background
    r0, c0 = max(top, 0), max(left, 0)
    r1, c1 = min(top + height, rows), min(left + width, cols)
    out[r0 - top : r1 - top, c0 - left : c1 - left] = rgba[r0:r1, c0:c1]
    return out  # a copy: the canvas is drawn on again for the PDF


def pages(n_items: int, per_page: int = PANELS_PER_PAGE) -> list[range]:
    """The items of each page: ``n_items`` in pages of at most ``per_page``.

    Examples
    --------
    >>> [list(p) for p in pages(8, 6)]
    [[0, 1, 2, 3, 4, 5], [6, 7]]
    """
    return [range(start, min(start + per_page, n_items)) for start in range(0, n_items, per_page)]


def page_name(stem: str, page: int) -> str:
    """File stem of page ``page`` (0-based): ``stem`` for the first, ``stem-2``, ... after it.

    Examples
    --------
    >>> page_name("sobol_pce", 0), page_name("sobol_pce", 1)
    ('sobol_pce', 'sobol_pce-2')
    """
    return stem if page == 0 else f"{stem}-{page + 1}"
