"""One self-contained HTML page of SVG plots and tables (inline SVG, inline CSS, nothing fetched:
it opens offline and can be mailed on): what the flight report (groundstation/adapters/recorder/flight_report.py)
and the campaign reports (groundstation/programs/lockstep/campaign_report.py) are built of.

Only the standard library and matplotlib; matplotlib is imported only when a figure is drawn, so
importing this module does not load it (the command line's start-up and the pure layers never do)."""

from __future__ import annotations

import html
import io
import math
import re
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

OURS, PAPER, REFERENCE = "#1f5fbf", "#c0392b", "#7f8c8d"  # our figures, the paper's, anything else
MOTOR_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")  # M1..M4
FIGURE_DPI = 100
CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; margin: 0;
       background: #f4f5f7; color: #1d2330; }
header { background: #1d2330; color: #fff; padding: 18px 28px; }
header h1 { margin: 0 0 4px; font-size: 22px; } header p { margin: 0; color: #c5cad6; font-size: 13px; }
main { padding: 18px 28px; max-width: 1500px; }
section { background: #fff; border-radius: 8px; padding: 14px 18px; margin: 0 0 18px;
          box-shadow: 0 1px 3px rgba(0,0,0,.08); }
h2 { font-size: 17px; margin: 0 0 10px; }
.grid { display: grid; grid-template-columns: repeat(auto-fill, minmax(560px, 1fr)); gap: 18px; }
figure { margin: 0; } figcaption { font-size: 13px; color: #4a5263; margin-top: 4px; }
svg.plot { width: 100%; height: auto; display: block; }
table { border-collapse: collapse; font-size: 13px; min-width: 50%; max-width: 100%; }
th, td { text-align: left; padding: 4px 8px; border-bottom: 1px solid #e3e6eb; vertical-align: top; }
th { background: #eef0f4; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.bad { color: #b03a2e; font-weight: 600; } .good { color: #1e8449; font-weight: 600; }
"""


# --- the page's parts ---------------------------------------------------------------------------
def new_figure(width_in: float = 7.0, height_in: float = 4.0, rows: int = 1, sharex: bool = True,
               height_ratios: Sequence[float] | None = None) -> tuple[Figure, Any]:
    """A figure (no pyplot: no global state, so reports may be drawn on several threads) and its
    `rows` axes, one above the other."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=FIGURE_DPI, layout="constrained")
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False, height_ratios=height_ratios)[:, 0]
    for ax in axes:
        ax.grid(True, color="#dde1e7", linewidth=0.6)
        ax.set_axisbelow(True)
    return fig, axes if rows > 1 else axes[0]


def top_view(ax: Axes, legend_fontsize: float) -> None:
    """Axes as the room seen from above (the flight report's and the fleet summary's): x and y in
    metres at one scale, and a legend."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=legend_fontsize, loc="lower left", framealpha=0.85)


def svg(fig: Figure, label: str) -> str:
    """The figure as an inline <svg> element that scales with the page (text drawn as paths: no
    font is needed to show it)."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    head_end = text.index(">")
    head = re.sub(r'\s(width|height)="[^"]*"', "", text[:head_end])
    return f'{head} class="plot" role="img" aria-label="{html.escape(label)}"{text[head_end:]}'


def figure(fig: Figure, caption: str) -> str:
    return f"<figure>{svg(fig, caption)}<figcaption>{html.escape(caption)}</figcaption></figure>"


def cell(value: Any) -> str:
    """A table cell: numbers right-aligned, everything escaped."""
    if isinstance(value, bool) or value is None:
        return f"<td>{html.escape(str(value).lower() if value is not None else '-')}</td>"
    if isinstance(value, int | float):
        text = f"{value:g}" if isinstance(value, float) and math.isfinite(value) else str(value)
        return f'<td class="num">{html.escape(text)}</td>'
    return f"<td>{html.escape(str(value))}</td>"


def table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A plain table (no header row when `header` is empty), every cell escaped."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows)
    return f"<table>{f'<thead><tr>{head}</tr></thead>' if head else ''}<tbody>{body}</tbody></table>"


def section(title: str, body: str) -> str:
    return f"<section><h2>{html.escape(title)}</h2>{body}</section>"


def page(title: str, subtitle: str, sections: Iterable[str]) -> str:
    """The whole document: no script, no link, no font or image fetched."""
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; "
        "img-src data:\">"
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
        f"<header><h1>{html.escape(title)}</h1><p>{html.escape(subtitle)}</p></header>"
        f"<main>{''.join(sections)}</main></body></html>\n"
    )


# --- how the paper draws it ---------------------------------------------------------------------
def cdf(ax: Axes, samples: Sequence[float], total: int, label: str, colour: str) -> None:
    """The empirical CDF of `samples` out of `total` trials (trials without a sample, a missed
    fault or a vehicle never back, keep the curve below 1, as they should)."""
    xs = sorted(samples)
    if total <= 0:
        return
    ys = [(i + 1) / total for i in range(len(xs))]
    ax.step([0.0, *xs], [0.0, *ys], where="post", color=colour, linewidth=2.0, label=label)
    ax.set_ylim(0.0, 1.02)
    ax.set_ylabel("CDF (share of trials)")


def mark_paper(ax: Axes, x: float, share: float, text: str) -> None:
    """The paper's figure as a point on the CDF: `share` of its trials within `x`."""
    ax.axvline(x, color=PAPER, linestyle="--", linewidth=1.2)
    ax.axhline(share, color=PAPER, linestyle=":", linewidth=1.0)
    ax.plot([x], [share], marker="*", markersize=15, color=PAPER, zorder=5, label=text, linestyle="none")
