"""Identification of a robot's dynamic parameters from recorded runs.

    from gtc.identification import load_run, identify, validate, validation_text
    ident = identify([load_run("run1")], gtc.Robot.fr3())
    print(ident.ols.table())                   # base parameters with standard errors
    ident.write("identified.urdf")             # + identified.gtc.json (armature, friction)
    gtc.Robot.from_urdf("identified.urdf").armature   # the identified armature

Pieces: stacked_regressor (C++, one call for T samples), differentiate (zero-phase
Butterworth + central differences), base_parameters / least_squares (QR with pivoting,
OLS with standard errors, the unexcited directions named), the consistent estimate
(cvxpy + Clarabel: pseudo-inertia LMI per body, log-det divergence to the prior, lambda
on held-out data), and the URDF + side file (output). Needs the `identify` extra
(cvxpy, clarabel) for the consistent estimate.
"""

from .base import BaseParameters, ExcitationError, LeastSquares, base_parameters, least_squares, unexcited_directions
from .consistent import IdentificationError
from .derivatives import differentiate, filter_signal
from .identify import (Identification, Run, RunError, identify, load_run, prior_robot, samples_from_result, validate,
                       validation_text)
from .output import read_side_file, side_file
from .regressor import stacked_regressor

__all__ = ["BaseParameters", "ExcitationError", "Identification", "IdentificationError", "LeastSquares", "Run", "RunError",
           "base_parameters", "differentiate", "filter_signal", "identify", "least_squares", "load_run", "prior_robot",
           "read_side_file", "samples_from_result", "side_file", "stacked_regressor", "unexcited_directions",
           "validate", "validation_text"]
