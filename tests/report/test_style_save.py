"""style.save: one layout and one Agg drawing per figure, files as savefig(bbox_inches="tight") gives.

The reference is matplotlib's own tight save of an identical figure: same size in pixels (to one
pixel: the box is rounded to whole pixels on either side), nearly the same pixels, and the PDF
a valid one-page file. A note outside the canvas must still be in the PNG (the box is then
rendered, not cropped).
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from uqmob.report import style


def _figure(note_below: bool = False):
    with style.context():
        fig = style.new_figure(style.COLUMN_WIDTH_IN, 2.5)
        ax = fig.subplots()
        ax.plot([0, 1, 2], [0, 1, 4], label="a line")
        ax.set_title("a title")
        ax.set_xlabel("x [m]")
        ax.legend()
        if note_below:
            fig.text(0.5, -0.05, "a note below the canvas", ha="center", va="top")
    return fig


def _tight(fig, path):
    with style.context():
        fig.savefig(path, format="png", dpi=style.DPI, bbox_inches="tight", pad_inches=style.PAD_IN)
    return np.asarray(Image.open(path).convert("RGB"), dtype=float)


def test_the_png_is_the_tight_figure_and_the_pdf_is_written(tmp_path):
    png = style.save(_figure(), tmp_path / "f.png")
    ours = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    theirs = _tight(_figure(), tmp_path / "ref.png")
    assert abs(ours.shape[0] - theirs.shape[0]) <= 1 and abs(ours.shape[1] - theirs.shape[1]) <= 1
    h, w = min(ours.shape[0], theirs.shape[0]), min(ours.shape[1], theirs.shape[1])
    assert np.abs(ours[:h, :w] - theirs[:h, :w]).mean() < 8.0  # sub-pixel shifts of edges only
    assert Image.open(png).info["dpi"][0] >= style.DPI - 0.01
    assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF")


def test_content_outside_the_canvas_is_kept(tmp_path):
    fig = _figure(note_below=True)
    canvas_rows = round(fig.get_figheight() * style.DPI)
    png = style.save(fig, tmp_path / "f.png")
    rows = Image.open(png).size[1]
    assert rows > canvas_rows  # the note below the canvas made the image taller
    assert abs(rows - _tight(_figure(note_below=True), tmp_path / "ref.png").shape[0]) <= 1


def test_deferred_saves_write_every_figure_as_a_serial_save_does(tmp_path):
    serial = [style.save(_figure(), tmp_path / f"serial{i}.png") for i in range(3)]
    with style.deferred_saves():
        deferred = [style.save(_figure(), tmp_path / f"deferred{i}.png") for i in range(3)]
        assert not any(p.exists() for p in deferred)  # written at the end
    for a, b in zip(serial, deferred, strict=True):
        assert np.array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b)))
        assert b.with_suffix(".pdf").read_bytes().startswith(b"%PDF")


def test_a_figure_that_cannot_be_drawn_fails_in_this_process(tmp_path):
    bad = _figure()
    bad.axes[0].set_title(r"$\frac$")  # mathtext that does not parse: drawing raises
    with pytest.raises(ValueError), style.deferred_saves():
        for i, fig in enumerate([_figure(), bad, _figure()]):
            style.save(fig, tmp_path / f"f{i}.png")
