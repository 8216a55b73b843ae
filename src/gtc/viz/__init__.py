"""Figures and replays of results (matplotlib, meshcat: imported only when drawing)."""

from ..simulation import result as _result
from .plots import plot_result as _plot_result
from .replay import write_replay as _write_replay

# Result.plot, Result.replay and Result.save(plot=, replay=) draw through these
# (gtc.simulation.result.WRITERS: the simulation layer does not import viz)
_result.WRITERS.update(plot=_plot_result, replay=_write_replay)
