"""matplotlib's Agg canvas with its text measured, laid out and drawn with less repeated work.

matplotlib 3.11's Agg renderer shapes every string twice (once to measure it, once to draw
it), reads the font's OS/2 and head tables at every measure of a text's box, and sets the
font size again before each glyph it renders (a glyph then takes about twice as long to
render: benchmarks/README.md). The same strings recur across optgait's figures (tick labels
such as "0.0" and "0.2", the same axis labels), so :class:`Renderer` keeps, for the life of
the process, each string's measure and glyph layout and each font's line metrics, and sets
a font's size only when it changes; forked copies of a process inherit what it has kept,
and a process can lay out texts before it draws them (:func:`learn_texts`). The pixels are
those of matplotlib's own renderer, byte for byte (tests/test_plot.py compares the two).

What is kept is keyed on the string, the font properties, the resolution and the hinting
setting (a layout also on the thread: it holds the thread's own font objects); it is
dropped when matplotlib's font settings (``rcParams`` ``font.*``, ``text.hinting``) change.
Strings with font features or a language set, mathtext and TeX take matplotlib's own path
(mathtext's parses are kept by one parser per thread).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib import font_manager, ft2font
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg, get_hinting_flag
from matplotlib.font_manager import FontProperties, get_font
from matplotlib.ft2font import FT2Font
from matplotlib.mathtext import MathTextParser

_RENDER_MODE: Any = getattr(ft2font, "RenderMode", None)  # matplotlib 3.10 and later
GLYPH_PATH = (tuple(int(part) for part in mpl.__version__.split(".")[:2]) == (3, 11)
              and _RENDER_MODE is not None and hasattr(FT2Font, "_layout")
              and hasattr(RendererAgg, "_draw_text_glyphs_and_boxes"))
"""Whether this matplotlib draws text glyph by glyph as 3.11 does, the path whose layouts and
glyph loop :class:`Renderer` replaces (private methods of that release: another release
takes matplotlib's own path, and only measures and line metrics are kept)."""

CACHE_LIMIT = 20_000
"""Entries kept per table before it is emptied: a process that draws many figures (a sweep's
report) does not grow without bound; one command's figures keep about a thousand."""

_MEASURES: dict[tuple[Any, ...], tuple[float, float, float]] = {}
"""(string, font key, dpi, hinting) -> width, height, descent [px] of a plain string."""
_LAYOUTS: dict[tuple[Any, ...], tuple[tuple[FT2Font, int, float, float], ...]] = {}
"""(string, font key, dpi, hinting, thread) -> (font, glyph index, x, y) of each glyph (the
fonts are the thread's own: matplotlib's ``get_font`` gives each thread its own objects,
which are not safe to share)."""
_HEIGHTS: dict[tuple[Any, ...], tuple[float, float, float]] = {}
"""(font key, dpi) -> ascent, descent, line gap [px] of the font (OS/2 or hhea table)."""
_MATH: dict[int, MathTextParser] = {}
"""Thread -> the mathtext parser of its every :class:`Renderer` (matplotlib makes one per
renderer; its parses hold the thread's fonts)."""
_FONT_SETTINGS: list[tuple[Any, ...]] = []
"""The font settings the tables were made under (at most one)."""


def _font_settings() -> tuple[Any, ...]:
    """The rcParams that decide which font a FontProperties names and how it is hinted."""
    rc = mpl.rcParams
    return (*(str(rc[key]) for key in rc if key.startswith("font.")), str(rc["text.hinting"]))


def forget_texts() -> None:
    """Empty the tables of measures, layouts and line metrics kept by this process."""
    _MEASURES.clear()
    _LAYOUTS.clear()
    _HEIGHTS.clear()


SavedTexts = tuple[dict[tuple[Any, ...], Any], ...]
"""What :func:`save_texts` returns: copies of the tables."""


def save_texts() -> SavedTexts:
    """Copies of the tables kept by this process, for :func:`restore_texts`."""
    return dict(_MEASURES), dict(_LAYOUTS), dict(_HEIGHTS)


def restore_texts(saved: SavedTexts) -> None:
    """Keep exactly what :func:`save_texts` returned (a benchmark's copy of a server)."""
    forget_texts()
    _MEASURES.update(saved[0])
    _LAYOUTS.update(saved[1])
    _HEIGHTS.update(saved[2])


def kept_texts() -> set[tuple[str, float]]:
    """(string, font size [pt]) of every plain string this process keeps work for."""
    return {(key[0], key[1][5]) for key in _MEASURES.keys() | _LAYOUTS.keys()}


def _check_settings() -> None:
    """Empty the tables when the font settings changed since they were filled."""
    settings = _font_settings()
    if _FONT_SETTINGS != [settings]:
        forget_texts()
        _FONT_SETTINGS[:] = [settings]


def _font_key(prop: FontProperties) -> tuple[Any, ...]:
    """What decides the font and size a FontProperties stands for (as its hash does)."""
    return (tuple(prop.get_family()), prop.get_style(), prop.get_variant(), prop.get_weight(),
            prop.get_stretch(), prop.get_size(), prop.get_file(), prop.get_math_fontfamily())


def _store(table: dict[tuple[Any, ...], Any], key: tuple[Any, ...], value: Any) -> None:
    if len(table) >= CACHE_LIMIT:
        table.clear()
    table[key] = value


class Renderer(RendererAgg):
    """:class:`~matplotlib.backends.backend_agg.RendererAgg` reusing text work (see module)."""

    def __init__(self, width: float, height: float, dpi: float) -> None:
        super().__init__(width, height, dpi)
        _check_settings()
        # its parses are kept per parser: one per thread of the process
        thread = threading.get_ident()
        parser = _MATH.get(thread)
        if parser is None:
            parser = _MATH[thread] = MathTextParser("path")
        self.mathtext_parser = parser

    def _get_font_height_metrics(self, prop: FontProperties
                                 ) -> tuple[float | None, float | None, float | None]:
        # matplotlib's Text._get_layout asks a renderer for these before reading the font's
        # tables itself; the same tables and arithmetic as its own, read once per font
        key = (_font_key(prop), self.dpi)
        found = _HEIGHTS.get(key)
        if found is None:
            font = get_font(font_manager.fontManager._find_fonts_by_props(prop))
            head = font.get_sfnt_table("head")
            tables: list[tuple[Mapping[str, Any] | None, str, str, str]] = [
                (font.get_sfnt_table("OS/2"), "sTypoLineGap", "sTypoAscender",
                 "sTypoDescender"),
                (font.get_sfnt_table("hhea"), "lineGap", "ascent", "descent")]
            for table, gap_key, ascent_key, descent_key in tables:
                if table is None or head is None:
                    continue
                scale = 1 / head["unitsPerEm"] * prop.get_size_in_points() * self.dpi / 72
                found = (table[ascent_key] * scale, -table[descent_key] * scale,
                         table[gap_key] * scale)
                break
            else:  # neither table: matplotlib measures the font instead
                return None, None, None
            _store(_HEIGHTS, key, found)
        ascent, descent, gap = found
        return ascent, descent, gap

    def get_text_width_height_descent(self, s: str, prop: FontProperties,
                                      ismath: Any) -> tuple[float, float, float]:
        """Width, height and descent [px] of ``s``: matplotlib's, kept per process."""
        if ismath:
            return super().get_text_width_height_descent(s, prop, ismath)
        key = (s, _font_key(prop), self.dpi, get_hinting_flag())
        found = _MEASURES.get(key)
        if found is None:
            found = super().get_text_width_height_descent(s, prop, ismath)
            _store(_MEASURES, key, found)
        return found

    def draw_text(self, gc: Any, x: float, y: float, s: str, prop: FontProperties,
                  angle: float, ismath: Any = False, mtext: Any = None) -> None:
        """Draw ``s`` as matplotlib does, its glyph layout kept per process."""
        if not GLYPH_PATH or ismath or (mtext is not None and (
                mtext.get_fontfeatures() is not None
                                             or mtext.get_language() is not None)):
            return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        flags = get_hinting_flag()
        key = (s, _font_key(prop), self.dpi, flags, threading.get_ident())
        glyphs = _LAYOUTS.get(key)
        if glyphs is None:
            glyphs = self._layout(s, prop, key)
        size = prop.get_size_in_points()
        self._draw_text_glyphs_and_boxes(
            gc, x, y, angle, ((font, size, index, 0, 1, dx, dy)
                              for font, index, dx, dy in glyphs), [])

    def _layout(self, s: str, prop: FontProperties, key: tuple[Any, ...]
                ) -> tuple[tuple[FT2Font, int, float, float], ...]:
        """(font, glyph index, x, y) of each glyph of ``s``, kept under ``key``."""
        font = self._prepare_font(prop)
        glyphs = tuple((item.ft_object, item.glyph_index, item.x, item.y)
                       for item in font._layout(s, flags=key[3]))
        _store(_LAYOUTS, key, glyphs)
        return glyphs

    def _draw_text_glyphs_and_boxes(self, gc: Any, x: float, y: float, angle: float,
                                    glyphs: Any, boxes: Any) -> None:
        # matplotlib's loop (the same positions and transforms), with a font's size set
        # only when it changes and each glyph transform built once
        cos = math.cos(math.radians(angle))
        sin = math.sin(math.radians(angle))
        flags = get_hinting_flag()
        antialiased = gc.get_antialiased()
        mode = _RENDER_MODE.NORMAL if antialiased else _RENDER_MODE.MONO
        rotation = np.array([[cos, -sin], [sin, cos]])
        transforms: dict[tuple[float, float], np.ndarray] = {}
        sized: tuple[FT2Font, float] | None = None
        height = self.height
        draw = self._renderer.draw_text_image
        for font, size, index, slant, extend, dx, dy in glyphs:  # dy is upwards
            if sized is None or sized[0] is not font or sized[1] != size:
                font.set_size(size, self.dpi)
                sized = (font, size)
            matrix = transforms.get((slant, extend))
            if matrix is None:
                matrix = transforms[slant, extend] = (
                    0x10000 * rotation @ [[extend, extend * slant], [0, 1]]
                ).round().astype(int)
            font._set_transform(matrix, [round(0x40 * (x + dx * cos - dy * sin)),
                                         round(0x40 * (height - y + dx * sin + dy * cos))])
            bitmap = font._render_glyph(index, flags, mode)
            buffer = bitmap.buffer
            if not antialiased:
                buffer *= 0xff
            draw(buffer, bitmap.left, int(height) - bitmap.top + buffer.shape[0], 0, gc)
        boxes = list(boxes)
        if boxes:  # mathtext's rules: matplotlib's own code
            super()._draw_text_glyphs_and_boxes(gc, x, y, angle, (), boxes)


class Canvas(FigureCanvasAgg):
    """:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg` drawing with :class:`Renderer`."""

    def get_renderer(self) -> Renderer:
        """The canvas's :class:`Renderer`, made anew when its size or resolution changed."""
        width, height = self.get_width_height(physical=True)
        key = width, height, self.figure.dpi
        if self._lastKey != key:
            self.renderer = Renderer(width, height, self.figure.dpi)
            self._lastKey = key
        return self.renderer


def learn_texts(texts: Iterable[tuple[str, FontProperties]], dpi: float,
                stop: Callable[[], bool] | None = None) -> None:
    """Measure and lay out each string in its font properties at ``dpi`` [dots per inch].

    The figures that then draw one of them (in this process or a copy forked from it) find
    its measure and glyph layout kept. ``stop``: asked before each string; learning ends
    when it returns ``True``.
    """
    renderer = Renderer(1, 1, dpi)
    flags = get_hinting_flag()
    for s, prop in texts:
        if stop is not None and stop():
            return
        renderer.get_text_width_height_descent(s, prop, False)
        key = (s, _font_key(prop), dpi, flags, threading.get_ident())
        if key not in _LAYOUTS:
            if GLYPH_PATH:
                renderer._layout(s, prop, key)
