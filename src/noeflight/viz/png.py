"""The PNG files of the pictures (topview.png, the plots, the snapshots).

matplotlib's own PNG writer (``savefig``) spent more time compressing than drawing: it writes
RGBA with zlib's default strategy at level 6 (0.21 s of fig6's top view). Our figures are
opaque, so the alpha channel is dropped (the same pixels, a quarter fewer bytes), and zlib's
run-length strategy (``VizParams.png_zlib_strategy``) compresses at a third of the time and
to a smaller file than matplotlib's PNG (fig6's top view: 0.06 s, 554 KB against 574 KB):
the pictures are flat fills and antialiased lines, mostly runs of one colour.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .params import VizParams


def save_png(fig, path, params: VizParams | None = None) -> Path:
    """Write ``fig`` as a PNG at ``params.dpi`` (the pixels ``fig.savefig(path, dpi=...)``
    gives, drawn by it: its size, face colour and dpi handling); returns the path."""
    import matplotlib
    from PIL import Image, PngImagePlugin

    params = params or VizParams()
    dpi = params.dpi
    buf = io.BytesIO()
    fig.savefig(buf, format="rgba", dpi=dpi)
    renderer = fig.canvas.get_renderer()  # the one savefig drew with, when at the figure's dpi
    w, h = int(renderer.width), int(renderer.height)
    raw = buf.getbuffer()
    if len(raw) != w * h * 4:  # drawn at another dpi than the figure's: matplotlib's writer
        fig.savefig(path, dpi=dpi)
        return Path(path)
    rgba = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 4)
    opaque = bool(rgba[..., 3].min() == 255)
    image = Image.fromarray(np.ascontiguousarray(rgba[..., :3]) if opaque else rgba)
    info = PngImagePlugin.PngInfo()  # the text matplotlib writes into its PNGs
    info.add_text(
        "Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    )
    image.save(
        path,
        format="png",
        pnginfo=info,
        dpi=(dpi, dpi),
        compress_level=params.png_compress_level,
        compress_type=params.png_zlib_strategy,
    )
    return Path(path)
