"""The README's images: committed, small, shown, and the ones docs/make_figures.py writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_figures", ROOT / "docs" /
                                                  "make_figures.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SCRIPT = _script()
IMAGES = sorted(SCRIPT.IMAGES)


def test_three_or_four_images() -> None:
    assert 3 <= len(IMAGES) <= 4, IMAGES


@pytest.mark.parametrize("name", IMAGES)
def test_image_is_a_small_committed_png_shown_in_the_readme(name: str) -> None:
    path = ROOT / "docs" / "images" / name
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{name}: not a PNG"
    assert len(data) <= SCRIPT.MAX_BYTES == 200_000, f"{name}: {len(data)} bytes"
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert f"](docs/images/{name})" in readme, f"README does not show {name}"


def test_save_small_keeps_under_the_limit(tmp_path: Path) -> None:
    """The size rule on a real figure: a dense one is saved at a lower resolution."""
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 3))
    ax = fig.add_subplot()
    rng = np.random.default_rng(0)
    ax.imshow(rng.random((400, 600)))  # noise does not compress: about 300 kB at 110 dpi
    size = SCRIPT.save_small(fig, tmp_path / "noise.png")
    assert size == (tmp_path / "noise.png").stat().st_size <= SCRIPT.MAX_BYTES
    fig.savefig(tmp_path / "full.png", dpi=SCRIPT.DPIS[0])
    assert (tmp_path / "full.png").stat().st_size > SCRIPT.MAX_BYTES  # the rule did act
