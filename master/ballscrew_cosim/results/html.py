"""Self-contained HTML pages: inline styles, figures as base64 data URIs, no script and no
network (a Content-Security-Policy that allows only inline styles and data: images says so to the
browser), and the compare page with an overlay plot of every failing series."""
from __future__ import annotations

import base64
import html
import io
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .compare import Comparison
from .formats import STATUS, cell, tolerance_text

CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"
STYLE = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;padding:16px;max-width:1180px;
     color:#222;line-height:1.4}
h1{font-size:1.5em;margin:.2em 0} h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.5em 0;font-size:.9em} th,td{border:1px solid #ccc;padding:3px 8px}
th{background:#f3f3f3;text-align:left} td.num{text-align:right;font-variant-numeric:tabular-nums}
.scroll{max-width:100%;overflow-x:auto}
img{max-width:100%;height:auto;display:block;margin:.5em 0}
.box{border:2px solid #c60;background:#fff4e5;padding:8px 12px;margin:.8em 0}
.ok{border-color:#393;background:#eef8ee} .fail{color:#b00;font-weight:bold}
code{background:#f3f3f3;padding:0 3px} .muted{color:#666}
"""


def esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def page(title: str, body: str) -> str:
    """A complete page: ``body`` is HTML."""
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{esc(title)}</title><style>{STYLE}</style></head>\n<body>\n{body}\n</body></html>\n")


def image(data: bytes, mime: str, alt: str, cls: str = "") -> str:
    """An ``<img>`` holding ``data`` inline."""
    uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    return f'<img src="{uri}" alt="{esc(alt)}"' + (f' class="{esc(cls)}"' if cls else "") + ">"


def figure_image(fig: Any, alt: str) -> str:
    """A matplotlib figure (made without pyplot, :mod:`.figures`) as an inline SVG ``<img>`` (vector:
    sharp at any zoom)."""
    import matplotlib

    buf = io.BytesIO()
    # a fixed id salt and no date: the same figure gives the same bytes (a report written again is the
    # same file); text as SVG text, not glyph paths: measured 1.8x faster to write and 1.3-2.4x smaller
    with matplotlib.rc_context({"svg.hashsalt": "ballscrew", "svg.fonttype": "none"}):
        fig.savefig(buf, format="svg", metadata={"Date": None})   # not bbox_inches="tight": it draws twice
    return image(buf.getvalue(), "image/svg+xml", alt)


def png_file_image(path: Path, alt: str) -> str:
    return image(path.read_bytes(), "image/png", alt)


def table(head: Iterable[str], rows: Iterable[Iterable[Any]], cls: str = "") -> str:
    """A table; a cell given as ``(text, number)`` is right-aligned and carries the exact number
    in ``data-value`` (what a test or a script reads back)."""
    out = [f'<div class="scroll"><table class="{esc(cls)}"><thead><tr>'
           + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr></thead><tbody>"]
    for row in rows:
        cells = []
        for c in row:
            if isinstance(c, tuple):
                text, value = c
                cells.append(f'<td class="num" data-value="{esc(repr(value))}">{esc(text)}</td>')
            else:
                cells.append(f"<td>{esc(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def write_page(path: Path, text: str) -> Path:
    """Write beside ``path`` and rename into place: a reader never sees half a page."""
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


def overlay_figure(r) -> str:
    """Reference, candidate and the tube of one failing series, the points outside marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6), layout="constrained")
    ax = fig.subplots()
    ref, cand, tube = r.reference_series, r.candidate_series, r.tube
    ax.fill_between(tube.time_s, tube.lower, tube.upper, color="tab:blue", alpha=0.2, lw=0,
                    label=f"tube (+/- {r.tolerance.time_s:g} s, +/- {r.allowed:.3g})")
    ax.plot(ref.time_s, ref.values, color="tab:blue", lw=1.2, label="reference")
    ax.plot(cand.time_s, cand.values, color="tab:red", lw=1.0, label="candidate")
    out = tube.outside
    ax.plot(cand.time_s[out], cand.values[out], "x", color="black", ms=5, label="outside")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r.key.split(".", 1)[-1])
    ax.set_title(r.key)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return figure_image(fig, f"{r.key}: reference, candidate and tolerance tube")


def compare_page(cmp: Comparison, title: str | None = None) -> str:
    """The HTML page of one comparison: verdict, every failing quantity, overlays, then all quantities."""
    return page(title or f"compare {cmp.scenario or ''}", compare_body(cmp, level=1))


def compare_body(cmp: Comparison, level: int = 1) -> str:
    """The body of :func:`compare_page` (``level``: heading level, 2 inside a regression summary)."""
    h, h2 = f"h{level}", f"h{level + 1}"
    n_fail = len(cmp.failures)
    verdict = (f'<div class="box {"ok" if cmp.passed else ""}">{len(cmp.results)} quantities, '
               f"{len(cmp.results) - n_fail} inside the tolerances, {n_fail} outside.</div>")
    parts = [f"<{h}>{esc(cmp.scenario or 'comparison')}</{h}>",
             f"<p>reference <code>{esc(cmp.reference)}</code>, candidate <code>{esc(cmp.candidate)}</code></p>",
             verdict] + [f'<p class="muted">note: {esc(n)}</p>' for n in cmp.notes]
    head = ("status", "quantity", "reference", "candidate", "difference", "tolerance", "why")
    if cmp.failures:
        parts.append(f"<{h2}>Outside the tolerances</{h2}>")
        parts.append(table(head, [_row(r) for r in cmp.failures], "failures"))
        for r in cmp.failures:
            if r.kind == "series" and r.tube is not None:
                parts.append(overlay_figure(r))
    parts.append(f"<{h2}>All quantities</{h2}>")
    parts.append(table(head, [_row(r) for r in cmp.results], "all"))
    return "\n".join(parts)


def _row(r) -> list:
    return [STATUS[r.passed], r.key, cell(r.reference), cell(r.candidate), cell(r.difference), tolerance_text(r),
            r.message]
