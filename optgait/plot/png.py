"""PNG files of drawn figures, encoded by zlib without PNG's row filters.

Pillow (which matplotlib's ``savefig`` uses) tries four row filters on every row and keeps
the one with the smallest sum, then deflates: for optgait's figures (large flat areas, thin
lines, text) the filters cost as much time as the compression and make the file no
smaller. Unfiltered rows (filter type 0) deflated at the same zlib level give files of the
same size in about a third of the time (benchmarks/README.md). The pixels are those of the
canvas, RGBA, 8 bits per channel, as matplotlib writes them; the file records the
resolution (pHYs) and the software (tEXt) as matplotlib's does.
"""

from __future__ import annotations

import struct
import zlib

import matplotlib as mpl
import numpy as np
from numpy.typing import NDArray

LEVEL = 3
"""zlib level: level 6 deflates about twice as long for files about 5 % smaller."""
SIGNATURE = b"\x89PNG\r\n\x1a\n"
"""The eight bytes every PNG file starts with."""


def _chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data and the CRC-32 of type and data."""
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def encode(rgba: NDArray[np.uint8], dpi: float, level: int = LEVEL) -> bytes:
    """The PNG file of an (height, width, 4) RGBA image drawn at ``dpi`` [dots per inch].

    ``level``: the zlib level (0-9). Raises ``ValueError`` for another shape or type.
    """
    image = np.asarray(rgba)
    if image.ndim != 3 or image.shape[2] != 4 or image.dtype != np.uint8:
        raise ValueError(f"rgba: an (height, width, 4) uint8 array is needed, got shape "
                         f"{image.shape} of {image.dtype}")
    if not 0 <= level <= 9:
        raise ValueError(f"level: a zlib level from 0 to 9 is needed, got {level}")
    height, width = image.shape[:2]
    rows = np.empty((height, 1 + 4 * width), dtype=np.uint8)
    rows[:, 0] = 0  # filter type 0 (none) on every row
    rows[:, 1:] = image.reshape(height, 4 * width)
    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)  # 8-bit RGBA
    per_metre = round(dpi / 0.0254)
    software = f"Matplotlib version{mpl.__version__}, https://matplotlib.org/"
    return b"".join([
        SIGNATURE,
        _chunk(b"IHDR", header),
        _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),  # 1: per metre
        _chunk(b"tEXt", b"Software\x00" + software.encode("latin-1")),
        _chunk(b"IDAT", zlib.compress(rows.data, level)),
        _chunk(b"IEND", b""),
    ])
