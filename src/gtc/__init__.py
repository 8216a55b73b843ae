"""gtc: passivity-based trajectory tracking for torque-controlled robot arms.

The Generalized robot Tracking Controller (GTC) and its corner cases PD+ and
Slotine-Li, on a real-time-safe C++ core (Pinocchio) with this Python API.
"""

from importlib.metadata import PackageNotFoundError, version

from ._core import ModelError, NonFiniteResultError
from .control.observer import MomentumObserver
from .models.robot import PhysicalConsistencyWarning, Robot
from .simulation.disturbances import FramePush, Pulse, Ramp, Step
from .simulation.plant import ElasticJoints, Friction, Measurement, Payload, PlantSpec
from .simulation.scenario import AdaptationWarning, Result, SampledDataWarning, Scenario, SimulationError, simulate
from .control.task import CartesianCircle, CartesianLine, SingularTaskError, TaskGTC
from .control.trajectory import CosineBlend, Hold, Quintic, Sampled, SumOfCosines, Trajectory, check_limits
from .analysis import tuning
from .control.joint import GTC, ComputedTorque, InertiaScaled, Internals, PDGravity, PDPlus, SlotineLi
from .control.adaptive import AdaptiveGTC, AdaptiveSlotineLi
from .hardware import run

try:
    __version__ = version("gtc")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0+unknown"

__all__ = [
    "CartesianCircle", "CartesianLine", "SingularTaskError", "TaskGTC",
    "CosineBlend", "ElasticJoints", "FramePush", "Friction", "Hold", "Measurement", "Payload", "PlantSpec", "Pulse",
    "Quintic", "Ramp", "Result", "Sampled", "Scenario", "SimulationError", "Step", "SumOfCosines",
    "check_limits", "run", "simulate",
    "AdaptiveGTC", "AdaptiveSlotineLi", "AdaptationWarning",
    "ComputedTorque", "GTC", "PDGravity", "tuning", "InertiaScaled", "Internals", "ModelError", "MomentumObserver", "PDPlus", "Robot", "SlotineLi", "__version__",
    "NonFiniteResultError", "PhysicalConsistencyWarning", "SampledDataWarning", "Trajectory"]
