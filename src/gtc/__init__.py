"""gtc: passivity-based trajectory tracking for torque-controlled robot arms.

The Generalized robot Tracking Controller (GTC) and its corner cases PD+ and
Slotine-Li, on a real-time-safe C++ core (Pinocchio) with this Python API.

Layout: the subpackages form layers, lowest first. A module imports (also lazily,
inside a function) from its own layer and the ones below, never in a circle.
tests/test_layout.py checks that gtc has no import cycle, and that gtc.simulation and
the two hardware descriptions of layer 2 import nothing from the layers above. One
import climbs today and is not checked: gtc.models.robot reads an identified model's
side file through gtc.identification.output.

    1. gtc._core, gtc._checks, gtc._results_dir, gtc._version   the C++ core, checks, files
    2. gtc.models, gtc.control,                                 robots, controllers, trajectories,
       gtc.hardware.spec, gtc.hardware.command                  a robot's limits and command filter
    3. gtc.simulation                                           plants, scenarios, results, rollouts
    4. gtc.analysis, gtc.identification, gtc.hardware,
       gtc.viz, gtc.paper                                       tuning, sweeps, the robot, figures, the paper
    5. gtc.cli, and this package                                the command line and the names below
"""

from ._version import __version__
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
from . import viz  # noqa: F401  (fills the writers of Result.plot and Result.replay: gtc.simulation.result)

__all__ = [
    "CartesianCircle", "CartesianLine", "SingularTaskError", "TaskGTC",
    "CosineBlend", "ElasticJoints", "FramePush", "Friction", "Hold", "Measurement", "Payload", "PlantSpec", "Pulse",
    "Quintic", "Ramp", "Result", "Sampled", "Scenario", "SimulationError", "Step", "SumOfCosines",
    "check_limits", "run", "simulate",
    "AdaptiveGTC", "AdaptiveSlotineLi", "AdaptationWarning",
    "ComputedTorque", "GTC", "PDGravity", "tuning", "InertiaScaled", "Internals", "ModelError", "MomentumObserver", "PDPlus", "Robot", "SlotineLi", "__version__",
    "NonFiniteResultError", "PhysicalConsistencyWarning", "SampledDataWarning", "Trajectory"]
