"""A figure as deterministic file bytes (PNG, PDF, SVG): no timestamps or software tags, so that a run and a later
``tippe-bif render`` of the same products write the same bytes.  Used by the study's render stage and the result
types' notebook display; it writes no file itself.
"""

from __future__ import annotations

from typing import Any

# zlib level of the PNGs: 3 is about as small as the default 6 on these line drawings, and half as slow
PNG_COMPRESS_LEVEL = 3


def figure_bytes(fig: Any, fmt: str, dpi: int) -> bytes:
    """A Figure as file bytes, deterministic (no timestamps or software tags).

    A PNG is drawn by Agg as savefig draws it and encoded here: as RGB when every pixel is opaque (the
    figures have an opaque background; the same picture, a quarter fewer bytes to compress), at
    PNG_COMPRESS_LEVEL.
    """
    import io

    if fmt == "png":
        return _png_bytes(fig, dpi)
    metadata = {"pdf": {"CreationDate": None, "ModDate": None}}.get(fmt)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    return buf.getvalue()


def _png_bytes(fig: Any, dpi: int) -> bytes:
    import io

    from PIL import Image

    raw = io.BytesIO()
    fig.savefig(raw, format="rgba", dpi=dpi)
    # the canvas size savefig drew: the figure's size at that dpi, truncated as FigureCanvasBase.get_width_height
    # does (with its 1e-8 pixel tolerance: 4.6 in at 50 dpi are 230 pixels, although 4.6 * 50 < 230)
    width, height = (int(v * dpi + 1e-8) for v in fig.get_size_inches())
    pixels = raw.getvalue()
    if len(pixels) != 4 * width * height:
        raise RuntimeError(f"unexpected canvas size: {len(pixels)} bytes for {width} x {height} pixels")
    image = Image.frombuffer("RGBA", (width, height), pixels, "raw", "RGBA", 0, 1)
    if image.getchannel("A").getextrema()[0] == 255:
        image = image.convert("RGB")
    buf = io.BytesIO()
    image.save(buf, format="png", dpi=(dpi, dpi), compress_level=PNG_COMPRESS_LEVEL)
    return buf.getvalue()


__all__ = ["PNG_COMPRESS_LEVEL", "figure_bytes"]
