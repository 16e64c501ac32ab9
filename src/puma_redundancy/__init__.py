"""puma_redundancy: redundancy resolvers side by side on a physics plant (Pinocchio
controller, MuJoCo plant), the resolvers of a thesis on the planar PUMA 560.

A run in a few lines::

    import puma_redundancy as pr

    result = pr.simulate("pinv_self_motion", pr.TrapezoidalCircle(center=(0.65, -0.25), radius=0.1))
    print(result.metrics["max_err_mm"], result.record.status)

``run_scenario(name, overrides)`` runs a named scenario (``python scripts/run_scenario.py --list``)."""

from .numerics import compile_target  # noqa: F401  (first: the kernels' CPU model, before any compile)
from .app.scenarios import Result, run_scenario, simulate
from .control.loop import Payload, Record
from .control.trajectory import TrapezoidalCircle
from .criteria import Criterion, make_criterion, register_criterion
from .criteria.criterion import Derivatives
from .criteria.check import check_criterion
from .errors import InvalidParameter, PumaRedundancyError, UnknownName
from .resolvers import Resolver, ResolverOutput, TaskCommand, VelocityResolver, make_resolver, register_resolver, support
from .robot.description import RobotDescription, register_robot, robot_description, robot_names
from .robot.model import MJCF_PATH, URDF_PATH, Kinematics, RobotModel
from .robot.plant import Obstacle, Plant
from .robot.task import Task

__all__ = ["Criterion", "Derivatives", "InvalidParameter", "Kinematics", "MJCF_PATH", "Obstacle", "Payload",
           "Plant", "PumaRedundancyError", "Record", "Resolver", "ResolverOutput", "Result", "RobotDescription",
           "RobotModel", "Task", "TaskCommand", "TrapezoidalCircle", "URDF_PATH", "UnknownName", "VelocityResolver",
           "check_criterion", "make_criterion", "make_resolver", "register_criterion", "register_resolver",
           "register_robot", "robot_description", "robot_names", "run_scenario", "simulate", "support"]
