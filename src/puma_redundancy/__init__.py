"""puma_redundancy: redundancy resolution for a planar PUMA 560 (Pinocchio controller,
MuJoCo plant, pluggable resolvers)."""

from .errors import InvalidParameter, PumaRedundancyError, UnknownName
from .robot.model import MJCF_PATH, URDF_PATH, Kinematics, RobotModel

__all__ = ["InvalidParameter", "Kinematics", "MJCF_PATH", "PumaRedundancyError", "RobotModel",
           "URDF_PATH", "UnknownName"]
