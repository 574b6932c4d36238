"""Specifications: robot descriptions (:mod:`.robot` planar, :mod:`.spatial` spatial arms from
:mod:`.urdf` files and :mod:`.dh` tables) and simulation scenarios (:mod:`.scenario`)."""

from .robot import (
    BUILTIN_URDF,
    PAPER_PARAMETERIZATION,
    PRESETS,
    LinkSpec,
    RobotSpec,
    load_robot,
    robot_names,
    spec_from_dict,
    spec_to_toml,
)
from .spatial import BodySpec, DHRow, Inertial, JointSpec, SpatialRobotSpec
from .urdf import load_urdf

__all__ = [
    "BUILTIN_URDF",
    "BodySpec",
    "DHRow",
    "Inertial",
    "JointSpec",
    "LinkSpec",
    "RobotSpec",
    "SpatialRobotSpec",
    "PRESETS",
    "PAPER_PARAMETERIZATION",
    "load_robot",
    "load_urdf",
    "robot_names",
    "spec_from_dict",
    "spec_to_toml",
]
