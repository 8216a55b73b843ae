"""Identification of a robot's dynamic parameters from recorded runs."""

from .derivatives import differentiate, filter_signal
from .regressor import stacked_regressor

__all__ = ["differentiate", "filter_signal", "stacked_regressor"]
