"""Self-contained HTML pages: inline style, images and plots as data URIs, no external URL.

A page written here opens from a file, offline, mailed or archived, and shows the same.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.ok td.outcome { color: #1a7f37; font-weight: 600; }
tr.failed td.outcome { color: #c62828; font-weight: 600; }
.muted { color: #777; }
img.frame { width: 320px; height: auto; }
"""
IMAGE_WIDTH_PX = 480  # frames are stored on the page at this width (the page shows them at 320)


def esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def page(title: str, body: Iterable[str]) -> str:
    """A complete HTML document (UTF-8, inline style) with ``body``'s parts in order."""
    parts = "\n".join(body)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{esc(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        f"<h1>{esc(title)}</h1>\n{parts}\n</body>\n</html>\n"
    )


def table(headers: Sequence[str], rows: Iterable[Sequence[str]], row_classes: Sequence[str] = ()) -> str:
    """A table; cells are HTML already (escape text with :func:`esc`), numbers right-aligned
    when passed through :func:`num`."""
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = []
    for i, row in enumerate(rows):
        cls = f' class="{row_classes[i]}"' if i < len(row_classes) else ""
        body.append(f"<tr{cls}>" + "".join(row) + "</tr>")
    return f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n" + "\n".join(body) + "\n</tbody>\n</table>"


def cell(value: Any, cls: str = "") -> str:
    """One escaped table cell."""
    return f'<td class="{cls}">{esc(value)}</td>' if cls else f"<td>{esc(value)}</td>"


def num(value: float | int | None, digits: int = 2, scale: float = 1.0, suffix: str = "") -> str:
    """A right-aligned numeric cell ("-" for None)."""
    text = "-" if value is None else f"{value * scale:.{digits}f}{suffix}"
    return f'<td class="num">{esc(text)}</td>'


def image_uri(path: Path, width_px: int = IMAGE_WIDTH_PX) -> str | None:
    """A JPEG data URI of the image at ``path``, resized to ``width_px``; None if unreadable."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        return None
    if img.shape[1] > width_px:
        h = round(img.shape[0] * width_px / img.shape[1])
        img = cv2.resize(img, (width_px, h), interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 80])
    return "data:image/jpeg;base64," + base64.b64encode(bytes(data)).decode() if ok else None


def png_uri(path: Path) -> str | None:
    """A PNG file as a data URI; None if there is none."""
    if not path.is_file():
        return None
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def figure_uri(fig: Any) -> str:
    """A matplotlib figure as a PNG data URI (the figure is closed)."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def img(uri: str | None, alt: str, cls: str = "") -> str:
    """An ``<img>`` of a data URI, or a note that the image is missing."""
    if uri is None:
        return f'<span class="muted">no image ({esc(alt)})</span>'
    klass = f' class="{cls}"' if cls else ""
    return f'<img{klass} src="{uri}" alt="{esc(alt)}">'


def series_figure(series: dict[str, tuple[list[int], list[float]]], ylabels: dict[str, str]) -> Any:
    """One small plot per named series against the attempt number."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(series), figsize=(4.2 * len(series), 2.8), squeeze=False)
    for ax, (name, (x, y)) in zip(axes[0], series.items(), strict=True):
        values = np.asarray(y, dtype=float)
        ax.plot(x, values, marker="o", markersize=3, linewidth=1)
        if len(values) and np.isfinite(values).any():
            ax.axhline(float(np.nanmedian(values)), color="grey", linewidth=0.8, linestyle="--")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("attempt")
        ax.set_ylabel(ylabels.get(name, ""))
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
