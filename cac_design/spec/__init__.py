"""Specifications: robot descriptions (:mod:`.robot`) and simulation scenarios (:mod:`.scenario`)."""

from .robot import PAPER_PARAMETERIZATION, PRESETS, LinkSpec, RobotSpec, load_robot, spec_from_dict, spec_to_toml

__all__ = ["LinkSpec", "RobotSpec", "PRESETS", "PAPER_PARAMETERIZATION", "load_robot", "spec_from_dict", "spec_to_toml"]
