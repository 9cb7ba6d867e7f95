"""What the study reports share: their page style and the docstring text they show as HTML.

The reports' "Definitions" come from the modules' docstrings, written in the reStructuredText
subset numpydoc uses: paragraphs, ``*`` bullet lists, ``**bold**``, ``*italic*``, ``literal``
and Sphinx roles such as :func:`robi.control.lqr`. :func:`rst_to_html` renders exactly that
subset (escaping everything else), so no raw markup reaches the page.
"""

from __future__ import annotations

import html
import math
import re
from pathlib import Path

from robi._files import write_atomic

__all__ = ["STYLE", "figure_png", "figure_sections", "legend_right", "plain_log_ticks",
           "rst_to_html", "side_legend_panels", "table_block", "write_page"]

#: the reports' CSS: readable at 1,280 px and on a phone, nothing wider than the page
STYLE = ("<meta name='viewport' content='width=device-width, initial-scale=1'>"
         "<style>body{font-family:system-ui,sans-serif;max-width:1180px;margin:auto;"
         "padding:0 12px;line-height:1.45}"
         "table{border-collapse:collapse;font-size:13px}"
         "td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
         "th{background:#f3f3f3}"
         ".wide{overflow-x:auto;max-width:100%}"
         "img{max-width:100%;height:auto}"
         "pre{white-space:pre-wrap;overflow-wrap:anywhere;background:#f7f7f7;padding:8px}"
         "code{background:#f3f3f3;padding:0 3px;overflow-wrap:anywhere}</style>")

_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")
_ITALIC = re.compile(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])")


def _inline(text: str) -> str:
    """Render the inline markup of one paragraph (the text escaped first)."""
    out = html.escape(" ".join(text.split()), quote=False)
    out = _ROLE.sub(lambda m: f"<code>{m.group(1)}</code>", out)
    out = _LITERAL.sub(lambda m: f"<code>{m.group(1)}</code>", out)
    out = _BOLD.sub(lambda m: f"<b>{m.group(1)}</b>", out)
    return _ITALIC.sub(lambda m: f"<i>{m.group(1)}</i>", out)


def rst_to_html(text: str) -> str:
    """Render docstring text (paragraphs, ``*``/``-`` bullets, inline markup) as HTML.

    Parameters
    ----------
    text : str
        reStructuredText in numpydoc's subset.

    Returns
    -------
    str
        HTML: ``<p>`` paragraphs and ``<ul>`` lists.
    """
    blocks = []
    for block in re.split(r"\n\s*\n", text.strip()):
        lines = block.splitlines()
        if lines and re.match(r"\s*[*-] ", lines[0]):
            items: list[list[str]] = []
            for line in lines:
                if re.match(r"\s*[*-] ", line):
                    items.append([re.sub(r"^\s*[*-] ", "", line)])
                elif items:
                    items[-1].append(line)
            blocks.append("<ul>" + "".join(f"<li>{_inline(' '.join(i))}</li>" for i in items)
                          + "</ul>")
        else:
            blocks.append(f"<p>{_inline(block)}</p>")
    return "\n".join(blocks)


def imports_for_reports() -> None:
    """Import what a study's results and report need: xarray (its first Dataset) and matplotlib.

    A study passes this as :func:`robi._parallel.fork_map`'s ``meanwhile``: the imports
    (1-2 s here) overlap the helpers' runs instead of preceding them, and the report's
    processes are forked with both loaded.
    """
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

    from robi.integrate.result import import_xarray

    import_xarray()


def figure_png(fig, dpi: int = 90) -> str:
    """Return a matplotlib figure as base64 PNG text, for an ``<img src='data:…'>``."""
    import base64

    from robi.viz.plots import png_bytes

    return base64.b64encode(png_bytes(fig, dpi)).decode("ascii")


def side_legend_panels(fig, rows: int, cols: int, legend: float = 1.65,
                       only_last: bool = False, sharey: bool = False) -> list:
    """Add rows × cols panels to ``fig``, with ``legend`` inches on the right for legends.

    Room right of every panel, or with ``only_last`` right of the last column only; with
    ``sharey`` the panels of a row share their y axis (its labels on the first only). The
    margins are fixed in inches (tick labels and axis labels of the reports' sizes):
    matplotlib's constrained layout measures every text twice, about 0.3 s a figure here.
    Returns the axes, row by row; put each legend with :func:`legend_right`.
    """
    width, height = fig.get_size_inches()
    left = 0.75  # inches: the y tick labels and y label of the first column
    between = 0.25 if sharey else 0.8  # the next column's own labels, if it has them
    if not only_last:
        between += legend
    panel_w = (width - left - legend - (cols - 1) * between) / cols
    bottom, top, gap = 0.55, 0.35, 0.7  # x label below, title above, both between rows
    panel_h = (height - bottom - top - (rows - 1) * gap) / rows
    fig.subplots_adjust(left=left / width, right=1 - legend / width, bottom=bottom / height,
                        top=1 - top / height, wspace=between / panel_w, hspace=gap / panel_h)
    axes = fig.subplots(rows, cols, sharey=sharey, squeeze=False)
    return [ax for row in axes for ax in row]


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power_of_ten(value: float, _pos=None) -> str:
    """Label a decade as 10 with a superscript exponent (plain text: "10⁻³"), others not."""
    if not value > 0:
        return ""
    exponent = round(math.log10(value))
    if abs(math.log10(value) - exponent) > 1e-9:
        return ""
    return "10" + str(exponent).translate(_SUPERSCRIPT)


def plain_log_ticks(axis) -> None:
    """Tick a log axis spanning two decades or more with plain-text decade labels.

    ``axis``: an Axis (``ax.yaxis``, ``ax.xaxis``), after the data are plotted. matplotlib's
    default labels each decade in mathtext (each label parsed and laid out as TeX) and puts
    eight minor ticks in every decade, every tick an object with two lines and two texts:
    the study's RMSE figure took 1.47 s to draw, 0.69 s with decade labels as text (the same
    digits, as Unicode superscripts) and minor ticks at 2 and 5. Narrower spans keep
    matplotlib's ticks (their minor ticks carry labels).
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    lo, hi = axis.get_data_interval()
    if not (lo > 0 and hi > 0 and math.log10(hi / lo) >= 2):
        return
    axis.set_major_formatter(FuncFormatter(_power_of_ten))
    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(NullFormatter())


def legend_right(ax, **kw) -> None:
    """Put ``ax``'s legend outside it, top right, in the room :func:`side_legend_panels` left."""
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def figure_sections(figures: dict[str, str]) -> list[str]:
    """Return one section per figure: its title as a heading over the embedded PNG.

    ``figures`` maps each title to base64 PNG text (:func:`figure_png`).
    """
    return [f"<h2>{html.escape(title)}</h2><img alt='{html.escape(title)}' "
            f"src='data:image/png;base64,{data}'>" for title, data in figures.items()]


def table_block(table_html: str) -> str:
    """Wrap a table so that a wide one scrolls inside its box, not the page."""
    return f"<div class='wide'>{table_html}</div>"


def write_page(path: Path, title: str, body: list[str]) -> Path:
    """Write a report page: the HTML around ``body`` (its parts), titled, in the reports' style.

    Atomically (a crash leaves the old page or the new one); returns ``path``.
    """
    parts = ["<!doctype html><html><head><meta charset='utf-8'>",
             f"<title>{html.escape(title)}</title>", STYLE + "</head><body>", *body,
             "</body></html>"]
    write_atomic(path, "\n".join(parts).encode("utf-8"))
    return path
