"""Identification of a robot's dynamic parameters from recorded runs."""

from .regressor import stacked_regressor

__all__ = ["stacked_regressor"]
