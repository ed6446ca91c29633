"""mecanum: dynamics, identification and control of four-wheel Mecanum vehicles.

Implements, checks and corrects Tong et al. (2024), *Study of the Dynamics of Automated
Guided Vehicle Using Mecanum Omnidirectional Wheel*. SI units throughout; degrees only at
the user boundary, in names that say so.
"""

from __future__ import annotations

from .drive import TorqueSchedule
from .simulate import simulate, simulate_batch
from .surface import SURFACE_PRESETS, Surface, load_surface_library, surface_preset
from .trajectory import BatchTrajectory, Trajectory
from .vehicle import Vehicle, Wheel, make_vehicle, paper_table_1, vehicle_preset

#: The rest of the user API, imported on first use (PEP 562) so that ``import mecanum``
#: stays quick for the command line: name -> module that defines it.
_LAZY = {
    # models and drives
    "MODELS": "dynamics",
    "UserInputError": "errors",
    "simulate_to_file": "streaming",
    "StreamedRun": "streaming",
    "Motor": "motor",
    "Battery": "motor",
    "WheelVelocityDrive": "drive_modes",
    "TwistDrive": "drive_modes",
    "speed_loop_gains": "drive_modes",
    "simulate_drive": "drive_sim",
    "DriveCommand": "drive_sim",
    "DriveRecord": "drive_sim",
    "load_vehicle_file": "config",
    "inverse_dynamics": "inverse",
    "size_motor": "sizing",
    # reference paths
    "REFERENCE_PATHS": "control.trajectories",
    "reference_path": "control.trajectories",
    "sinusoid": "control.trajectories",
    "line": "control.trajectories",
    "circle": "control.trajectories",
    "figure_eight": "control.trajectories",
    "waypoints": "control.trajectories",
    # controllers and tracking
    "FuzzySystem": "control",
    "PaperControllerDesign": "control",
    "PIDGains": "control",
    "read_fis": "control",
    "write_fis": "control",
    "load_controller_file": "control",
    "TrackingController": "tracking",
    "track": "tracking",
    "run_tracking": "tracking",
    "load_tracking_scenario": "tracking",
    "tune_pid": "tracking",
    "tune": "tracking",
    "TuneResult": "tracking",
    "derive_controller": "control.derived",
    # identification (``mecanum.identify`` is the package; its functions live there)
    "identify_log": "identify",
    # interchange
    "mecanum_drive_controller_params": "ros2",
    "odometry_frame": "ros2",
}


def _package_version() -> str:
    """The installed distribution's version (or a source tree's placeholder). Looked up on
    first use: importing importlib.metadata and scanning the installed distributions took
    ~0.12 s of every command's start."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mecanum")
    except PackageNotFoundError:  # running from a source tree
        return "0.0.0+src"


def __getattr__(name: str):
    if name == "__version__":
        globals()[name] = value = _package_version()
        return value
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'mecanum' has no attribute {name!r}")
    from importlib import import_module

    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})


__all__ = [
    "SURFACE_PRESETS",
    "BatchTrajectory",
    "Surface",
    "TorqueSchedule",
    "Trajectory",
    "Vehicle",
    "Wheel",
    "load_surface_library",
    "make_vehicle",
    "paper_table_1",
    "simulate",
    "simulate_batch",
    "surface_preset",
    "vehicle_preset",
    *_LAZY,
]
