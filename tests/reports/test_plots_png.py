"""The plots' own PNG writer: the pixels matplotlib renders, in a file any PNG reader decodes.

Decoded with Pillow (an independent PNG reader) and compared with what matplotlib's own
``savefig`` writes for the same figure: pixel for pixel, same size, same resolution."""

from __future__ import annotations

import numpy as np
import pytest

from uavguide import plots

PIL = pytest.importorskip("PIL.Image")


def _figure(plt):
    """A figure with what the plots draw: long lines, dashes, text, a legend, a shaded span."""
    t = np.linspace(0.0, 300.0, 18001)
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 5.2), sharex=True)
    axes[0].plot(t, np.sin(t / 7.0) * 20.0, lw=1.0, label="roll")
    axes[0].plot(t, np.cos(t / 5.0) * 15.0, lw=1.0, ls="--", label="command")
    axes[1].axvspan(0.0, 60.0, color="0.85", alpha=0.5, lw=0, label="transient")
    axes[1].plot(t, np.abs(np.sin(t / 3.0)), lw=0.8, label="error")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    axes[0].set_title("a: ±35°, law gvf")
    return fig


def test_the_png_holds_exactly_the_pixels_matplotlib_writes(tmp_path):
    plt = plots._pyplot()
    ours, theirs = tmp_path / "ours.png", tmp_path / "theirs.png"
    fig = _figure(plt)
    try:
        plots._save(fig, ours)
    finally:
        plt.close(fig)
    fig = _figure(plt)
    try:
        fig.tight_layout()
        fig.savefig(theirs, dpi=plots.DPI)        # matplotlib's own writer (Pillow, adaptive filters)
    finally:
        plt.close(fig)
    a, b = PIL.open(ours), PIL.open(theirs)
    assert a.format == "PNG" and a.mode == b.mode == "RGBA"
    assert a.size == b.size == (int(9.0 * plots.DPI), int(5.2 * plots.DPI))
    pa, pb = np.asarray(a), np.asarray(b)
    assert np.array_equal(pa, pb), f"{np.count_nonzero(np.any(pa != pb, axis=-1))} pixels differ"
    assert len(np.unique(pa.reshape(-1, 4), axis=0)) > 50        # a real drawing, not a blank page
    assert a.info["dpi"] == b.info["dpi"] == pytest.approx((plots.DPI, plots.DPI), abs=0.02)   # whole px/m
    assert a.info["Software"].startswith("Matplotlib version")


def test_png_bytes_round_trip_an_arbitrary_image():
    rng = np.random.default_rng(1)
    rgba = rng.integers(0, 256, size=(7, 5, 4), dtype=np.uint8)     # odd sizes, every byte value
    import io

    im = PIL.open(io.BytesIO(plots._png_bytes(rgba, 72.0, "test")))
    im.load()                                                          # decodes and checks the CRCs
    assert im.size == (5, 7) and im.mode == "RGBA"
    assert np.array_equal(np.asarray(im), rgba)
    assert im.info["dpi"] == pytest.approx((72.0, 72.0), abs=0.01) and im.info["Software"] == "test"
