"""Shared look of every figure: context colours, font sizes, and ``save``.

Figures are built on ``matplotlib.figure.Figure`` (no pyplot, no global state): draw inside
``with style.context():`` so the font sizes apply, then ``style.save(fig, path)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from psl_repro import atomic

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# matplotlib is imported where a figure is drawn, not here: the report's process reads every
# figure's frames without it (docs/performance.md, Report)

#: Fixed colours of the three paper contexts (Okabe-Ito, colour-blind safe), used by all figures.
CONTEXT_COLORS: dict[str, str] = {
    "ToKitchen": "#D55E00",  # vermillion
    "ToTV": "#0072B2",  # blue
    "GoOut": "#009E73",  # bluish green
}
#: Colours for contexts of user maps, in order of first use.
EXTRA_COLORS = ("#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
MODE_STYLES = {"overt": "-", "covert": "--"}

WALL_COLOR = "#222222"
FURNITURE_FACE = "#d9d4cc"
FURNITURE_EDGE = "#6b645b"
AREA_COLOR = "#555555"

FONT_SIZE = 9
SMALL_SIZE = 7
TITLE_SIZE = 10
DPI = 150
PNG_COMPRESS_LEVEL = 3

RC = {
    "font.size": FONT_SIZE,
    "axes.titlesize": TITLE_SIZE,
    "axes.labelsize": FONT_SIZE,
    "xtick.labelsize": SMALL_SIZE + 1,
    "ytick.labelsize": SMALL_SIZE + 1,
    "legend.fontsize": SMALL_SIZE + 1,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "savefig.dpi": DPI,
}


def preload() -> None:
    """Import what drawing needs (matplotlib, its Agg backend and the artists the figures use), as a
    figure worker does before its first figure arrives."""
    import importlib

    for name in ("matplotlib.figure", "matplotlib.backends.backend_agg", "matplotlib.collections",
                 "matplotlib.lines", "matplotlib.patches", "PIL.PngImagePlugin"):
        importlib.import_module(name)


#: Figures 10 and 11 are wide (three panels) and shown at the report's width (1200 px for
#: about 1750): their text is drawn this much larger to stay legible there
DENSE = 1.35


def context(scale: float = 1.0):
    """A matplotlib rc context with the house style; ``scale`` enlarges every font size."""
    import matplotlib

    return matplotlib.rc_context({k: v * scale if k.endswith("size") else v for k, v in RC.items()})


def context_color(name: str, known: tuple[str, ...] = ()) -> str:
    """The colour of a context; other names take EXTRA_COLORS by their position in ``known``."""
    if name in CONTEXT_COLORS:
        return CONTEXT_COLORS[name]
    others = [k for k in known if k not in CONTEXT_COLORS]
    i = others.index(name) if name in others else len(others)
    return EXTRA_COLORS[i % len(EXTRA_COLORS)]


def figure(width: float, height: float, fixed: dict | None = None) -> Figure:
    """A new figure (inches), not registered with pyplot: with constrained layout, or with the fixed
    margins and gaps ``fixed`` (``subplots_adjust``'s fractions: left, right, bottom, top, wspace,
    hspace; ``{}`` for a figure whose axes are all placed by :func:`place`), which draws in about a
    quarter less time (no layout solve and no extra draw for it; docs/performance.md, Report). A fixed
    figure places its legend below the axes by :func:`bottom_legend`, its title by :func:`suptitle`
    and a colour bar in an axes of its own (``fig.colorbar(..., cax=place(...))``)."""
    from matplotlib.figure import Figure

    if fixed is not None:
        fig = Figure(figsize=(width, height))
        fig.subplots_adjust(**fixed)
        return fig
    return Figure(figsize=(width, height), layout="constrained")


def place(fig: Figure, left: float, bottom: float, width: float, height: float, **kwargs):
    """An axes of a fixed figure at a place given in inches from its lower left corner."""
    w, h = fig.get_size_inches()
    return fig.add_axes((left / w, bottom / h, width / w, height / h), **kwargs)


#: the gap above a fixed figure's title (inches): constrained layout's padding
TITLE_PAD = 0.04


def suptitle(fig: Figure, text: str, **kwargs):
    """The figure's title, ``TITLE_PAD`` below its top edge (where constrained layout puts it)."""
    return fig.suptitle(text, y=1.0 - TITLE_PAD / fig.get_figheight(), **kwargs)


def bottom_legend(fig: Figure, **kwargs):
    """A figure legend centred below the axes: outside them under constrained layout, in the bottom
    margin of a fixed figure (:func:`figure`)."""
    if fig.get_layout_engine() is not None:
        return fig.legend(loc="outside lower center", frameon=False, **kwargs)
    return fig.legend(loc="lower center", bbox_to_anchor=(0.5, 0.0), frameon=False, **kwargs)


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG (creating folders) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # zlib level 3, not Pillow's 6: the same pixels, 1 % larger files, a third less encoding time
    # (docs/performance.md, Report); whole or not at all (docs/failure.md)
    atomic.save_figure(fig, path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return path
