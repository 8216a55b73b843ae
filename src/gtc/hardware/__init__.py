"""Running gtc's controllers on a robot: the Franka FR3 through pylibfranka.

    gtc.run(scenario, robot_ip="172.16.0.2")      # gtc.hardware.franka.run
    FrankaSpec(...)                              # the [hardware] table of a scenario file
    CommandFilter(...)                           # the torque interface's rules, on every tick

gtc.hardware.franka's docstring says what the loop sends, when it stops and
what it logs. pylibfranka is imported only when a run starts.
"""

from .command import FCI_MAX_TORQUE_RATE, CommandFilter
from .spec import FrankaSpec


def run(scenario, *, robot_ip=None, hardware=None, progress=None, raise_on_failure=True, client=None):
    """gtc.hardware.franka.run: the scenario on a Franka FR3 (see its docstring)."""
    from . import franka

    return franka.run(scenario, robot_ip=robot_ip, hardware=hardware, progress=progress,
                      raise_on_failure=raise_on_failure, client=client)


def __getattr__(name):
    if name in ("RobotRunError", "RealtimeWarning"):
        from . import franka

        return getattr(franka, name)
    raise AttributeError(f"module 'gtc.hardware' has no attribute {name!r}")


__all__ = ["CommandFilter", "FCI_MAX_TORQUE_RATE", "FrankaSpec", "run", "RobotRunError", "RealtimeWarning"]
