"""The validation figure: measured against predicted joint torque over time, per joint.

    v = validate(ident, load_run("held_out"))
    plot_validation(v, "validation.png")        # gtc's single-file writer, kind "identify-plot"

validation_series makes the data (the arrays of validate itself, nothing
recomputed), validation_figure draws only that data, plot_validation writes the
PNG with gtc's marker in a text chunk (matplotlib's "Description" metadata), so
that gtc later replaces its own figure and refuses a user's file.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .identify import ESTIMATES

PLOT_KIND = "identify-plot"
_STYLE = {"measured": dict(color="black", lw=1.4), "prior": dict(color="tab:gray", lw=1.0, ls="--"),
          "ols": dict(color="tab:blue", lw=1.0), "consistent": dict(color="tab:red", lw=1.0)}


def validation_series(v: dict) -> list:
    """Per joint: {"joint": name, "t": (T,) [s], "measured": (T,) [Nm], and one (T,) [Nm]
    per estimate in ESTIMATES}, each a view of validate's own arrays (v["t"],
    v["measured"][:, j], v["predicted"][estimate][:, j])."""
    for key in ("t", "measured", "predicted"):
        if key not in v:
            raise ValueError(f"v: expected the output of gtc.identification.validate (with '{key}'), got keys {sorted(v)}")
    out = []
    for j, name in enumerate(v["joint_names"]):
        s = {"joint": name, "t": v["t"], "measured": v["measured"][:, j]}
        for k in ESTIMATES:
            s[k] = v["predicted"][k][:, j]
        out.append(s)
    return out


def validation_figure(series: list, title: str = ""):
    """A matplotlib figure of validation_series's data: one axis per joint, the measured
    torque and each estimate's prediction against time, the RMS error in the legend
    computed from the plotted arrays."""
    from ..viz.plots import _pyplot

    plt = _pyplot()
    n = len(series)
    fig, axes = plt.subplots(n, 1, figsize=(10, 1.8 * n + 0.8), sharex=True, squeeze=False)
    for ax, s in zip(axes[:, 0], series):
        ax.plot(s["t"], s["measured"], label="measured", **_STYLE["measured"])
        for k in ESTIMATES:
            rms = float(np.sqrt(np.mean((s[k] - s["measured"]) ** 2)))
            ax.plot(s["t"], s[k], label=f"{k} (RMS err {rms:.3g})", **_STYLE[k])
        ax.set_ylabel(f"{s['joint']}\n[Nm]", fontsize=8)
        ax.legend(fontsize=7, loc="upper right", ncol=4)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_validation(v: dict, path, name: str = "path") -> Path:
    """Write the validation figure of validate's output v to path (PNG) through
    gtc._results_dir.write_file (kind "identify-plot"): a new file, or gtc's own figure
    replaced; anything else refused (ResultsDirError naming `name`)."""
    from .. import _results_dir
    from ..viz.plots import _pyplot

    if not str(path).endswith(".png"):
        raise ValueError(f"{name}: expected a file name ending in .png, got {str(path)!r}")
    _results_dir.check_file_writable(path, PLOT_KIND, name)  # before drawing
    fig = validation_figure(validation_series(v), title=f"torque prediction on {v['source']}")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Description": _results_dir.file_marker(PLOT_KIND)})
    _pyplot().close(fig)
    return _results_dir.write_file(path, buf.getvalue(), PLOT_KIND, name)
