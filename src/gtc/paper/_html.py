"""The report's figure and HTML helpers, shared by gtc.paper.report and the studies
whose sections it writes (gtc.paper.adaptation): matplotlib without a display, a
figure saved and closed, a range over seeds as text, a table as HTML."""

from __future__ import annotations

import html

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)


def _rng(x, scale=1.0, fmt=".2f") -> str:
    """A seed range as text: 'lo-hi', or one value when they agree at this precision."""
    lo, hi = f"{scale * np.min(x):{fmt}}", f"{scale * np.max(x):{fmt}}"
    return lo if lo == hi else f"{lo}-{hi}"


def _table_html(rows, header) -> str:
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"
