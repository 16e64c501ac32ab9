r"""Robot descriptions: which files make a robot, and the robot they load into.

A :class:`RobotDescription` names the file Pinocchio reads (the controller's model: a URDF
or an MJCF), the tool frame, the MJCF the plant loads (or none: the MJCF itself, or one
generated in memory from the URDF by :mod:`.plant_spec`), the joints held fixed, the
reflected rotor inertias and a home posture. :meth:`RobotDescription.load` gives a
:class:`LoadedRobot`: the Pinocchio model of the moving joints (revolute only) and a fresh
MuJoCo ``MjSpec`` of the plant on demand, both checked to describe the same robot
(:func:`check_agreement`: tool pose, mass matrix and bias torques at random states agree to
:data:`AGREEMENT_TOL` relative, or the robot is refused).

The registry :data:`ROBOTS` holds the shipped robots (:func:`robot_names`);
:func:`robot_description` also accepts a path to a ``.urdf`` or ``.xml`` (MJCF) file.

- ``puma560_planar``: the thesis's planar PUMA 560 (joints 2, 3, 5; models/puma560_planar.*).
- ``puma560_planar_thesis``: the same chain in the thesis's own geometry (its table A.1's
  a3 = −0.0203 m, d4 = 0.4331 m and the 0.0563 m tool of its worked example, ch. IV;
  models/puma560_planar_thesis.*).
- ``puma560``: the full six-joint PUMA 560 from the same Corke & Armstrong-Hélouvry (1994)
  parameters (models/puma560.*); with joints 1, 4, 6 locked at 0 it is the planar chain.
- ``panda``: Franka Emika Panda (example-robot-data), fingers locked closed, tool at the TCP.
- ``ur5``: Universal Robots UR5 (example-robot-data), tool at ``tool0`` (the flange).
- ``xarm7``: UFACTORY xArm 7 (example-robot-data): a second redundant 7-joint arm, with
  a joint offset the Panda lacks, whose meshes are all STL (so the plant keeps them all).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import InvalidParameter, UnknownName
from ..registry import Registry
from . import puma560 as P
from .plant_spec import TOOL_SITE, example_robot_data_share, normalise, urdf_spec

#: The robot files shipped with the package.
MODELS_DIR = Path(str(resources.files("puma_redundancy") / "models"))

#: Largest relative disagreement between Pinocchio and MuJoCo a robot may show
#: (:func:`check_agreement`); both evaluate the same rigid-body model in float64, so
#: anything above round-off means the two files are not the same robot.
AGREEMENT_TOL = 1e-8

#: Joint speed [rad/s] of the random states where a joint has no finite velocity limit.
_CHECK_SPEED = 2.0
#: MJCF has no field for joint velocity limits: a ``<custom><numeric name=...>`` of this
#: name (one value per controlled joint [rad/s]) gives them.
VELOCITY_NUMERIC = "velocity_limit"

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


@dataclass(frozen=True)
class RobotDescription:
    """The files and choices that make a robot.

    Attributes:
        name: registry name, or the file's stem.
        source: the URDF or MJCF Pinocchio reads (the controller's model).
        tool_frame: frame of the controller's model (URDF link or joint, MJCF body or site)
            whose origin and orientation are the tool's.
        plant: the MJCF the plant loads; ``None``: ``source`` itself if it is MJCF, else an
            MJCF generated in memory from the URDF.
        locked: joints held at fixed values [rad or m], removed from the model and the plant.
        armature: reflected rotor inertias [kg m²] per controlled joint; ``None``: the
            MJCF's joint armature (0 for a URDF, which has no field for it).
        home: home posture [rad]; ``None``: the MJCF's ``home`` keyframe if any, else the
            neutral configuration (every joint at 0).
        deceleration: deceleration coefficients β [1/s] per controlled joint (the
            velocity-aware joint-limit criterion's, :class:`..model.RobotModel`); ``None``:
            :data:`..model.DEFAULT_DECELERATION` on every joint.
        summary: one line for listings.
    """

    name: str
    source: str
    tool_frame: str
    plant: str | None = None
    locked: tuple[tuple[str, float], ...] = ()
    armature: tuple[float, ...] | None = None
    home: tuple[float, ...] | None = None
    deceleration: tuple[float, ...] | None = None
    summary: str = ""

    def load(self) -> "LoadedRobot":
        """The robot's model and plant, checked to agree; cached per description.
        Raises InvalidParameter (one line) on a bad file, frame, joint or disagreement."""
        return _load(self)


class LoadedRobot:
    """A loaded robot: the controller's Pinocchio model and the plant's MuJoCo spec.

    Attributes:
        description: what it was loaded from.
        model: a fresh copy, on each access, of the Pinocchio model of the controlled
            joints (revolute, nq = nv, armature and the four limit vectors set), so a user
            may change its inertias (a payload) without touching another user's model.
        tool_frame: the tool's frame name in ``model``.
        home: home posture [rad] (nq,).
        joint_names: the model's joints, in its order (the plant's qpos order too).
        link_geoms: the plant's geoms that take part in obstacle contacts and clearances.
        deceleration: β [1/s] per controlled joint, or None (the description's).
    """

    def __init__(self, description: RobotDescription, model: pin.Model, home: np.ndarray,
                 link_geoms: tuple[str, ...], build_spec):
        self.description = description
        self._model = model
        self.tool_frame = description.tool_frame
        self.home = home
        self.joint_names = tuple(model.names[j] for j in range(1, model.njoints))
        self.link_geoms = link_geoms
        self.deceleration = description.deceleration
        self._build_spec = build_spec

    @property
    def model(self) -> pin.Model:
        return pin.Model(self._model)

    @property
    def nq(self) -> int:
        return self._model.nq

    def plant_spec(self) -> mujoco.MjSpec:
        """A fresh MuJoCo spec of the plant (the caller adds obstacles to it and compiles it)."""
        return self._build_spec()[0]

    def __repr__(self) -> str:
        return f"LoadedRobot({self.description.name!r}, nq={self.nq}, tool_frame={self.tool_frame!r})"


# -- loading ----------------------------------------------------------------------------------

def _kind(path: Path) -> str:
    """'urdf' or 'mjcf', by the file's extension and its root element."""
    if not path.is_file():
        raise InvalidParameter(f"robot file {path} does not exist; valid: a registered robot name or "
                               "an existing .urdf or .xml (MJCF) file")
    ext = path.suffix.lower()
    if ext not in (".urdf", ".xml"):
        raise InvalidParameter(f"robot file {path}: unknown extension {ext!r}; valid: .urdf or .xml (MJCF)")
    try:
        root = ET.parse(path).getroot().tag
    except ET.ParseError as e:
        raise InvalidParameter(f"robot file {path} is not valid XML ({e}); valid: a URDF or MJCF file") from None
    expected = {".urdf": "robot", ".xml": "mujoco"}[ext]
    if root != expected:
        raise InvalidParameter(f"robot file {path}: root element <{root}>, a {ext} robot needs <{expected}> "
                               f"({'URDF' if ext == '.urdf' else 'MJCF'})")
    return "urdf" if ext == ".urdf" else "mjcf"


def _pin_model(path: Path, kind: str) -> pin.Model:
    try:
        return pin.buildModelFromUrdf(str(path)) if kind == "urdf" else pin.buildModelFromMJCF(str(path))
    except (RuntimeError, ValueError) as e:
        raise InvalidParameter(f"Pinocchio cannot read {path}: {str(e).splitlines()[0]}") from None


def _source_spec(desc: RobotDescription, kind: str) -> mujoco.MjSpec:
    """The plant's spec as the files give it, before :func:`.plant_spec.normalise`."""
    if desc.plant is None and kind == "urdf":
        return urdf_spec(Path(desc.source))
    path = Path(desc.plant or desc.source)
    if desc.plant is not None and _kind(path) != "mjcf":
        raise InvalidParameter(f"robot {desc.name!r}: plant {path} is not an MJCF (.xml) file")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as e:
        raise InvalidParameter(f"MuJoCo cannot read {path}: {str(e).splitlines()[0]}") from None


def _limited(flag, bounds) -> bool:
    """Whether a range is in force: limited, or "auto" with a range given (autolimits)."""
    return flag == mujoco.mjtLimited.mjLIMITED_TRUE or (
        flag == mujoco.mjtLimited.mjLIMITED_AUTO and float(bounds[0]) < float(bounds[1]))


def _actuated(spec: mujoco.MjSpec) -> dict[str, float]:
    """Joint name → torque limit [N m] of the file's joint actuators (motor ctrlrange × gear,
    else the actuator's forcerange, else the joint's actuatorfrcrange; inf if none)."""
    out = {}
    for act in spec.actuators:
        if act.trntype != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        limit = np.inf
        if _limited(act.forcelimited, act.forcerange):
            limit = float(np.max(np.abs(act.forcerange)))
        elif _limited(act.ctrllimited, act.ctrlrange) and act.biastype == mujoco.mjtBias.mjBIAS_NONE:
            limit = float(np.max(np.abs(act.ctrlrange)) * abs(act.gear[0]) * abs(act.gainprm[0]))
        out[act.target] = limit
    for joint in spec.joints:
        if joint.name in out and _limited(joint.actfrclimited, joint.actfrcrange):
            out[joint.name] = min(out[joint.name], float(np.max(np.abs(joint.actfrcrange))))
    return out


def _frame_names(model: pin.Model, n: int = 8) -> str:
    names = [f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    return ", ".join(names[-n:])


def _reduce(desc: RobotDescription, full: pin.Model, locked: dict[str, float]) -> pin.Model:
    """The model of the unlocked joints, after checking that they are all revolute."""
    names = [full.names[j] for j in range(1, full.njoints)]
    for name in locked:
        if name not in names:
            raise InvalidParameter(f"robot {desc.name!r}: locked joint {name!r} is not in the model; "
                                   f"valid: {', '.join(names)}")
    for j, name in enumerate(names, start=1):
        kind = full.joints[j].shortname()
        if name not in locked and kind not in _REVOLUTE:
            raise InvalidParameter(f"robot {desc.name!r}: joint {name!r} is {kind}, not revolute with limits; "
                                   f"valid: revolute joints only (lock the others with `locked`)")
    q_ref = pin.neutral(full)
    for name, value in locked.items():
        q_ref[full.idx_qs[full.getJointId(name)]] = value
    ids = [full.getJointId(n) for n in locked]
    return pin.buildReducedModel(full, ids, q_ref) if ids else pin.Model(full)


def _mjcf_limits(desc, model, source_spec, kind) -> None:
    """Effort and velocity limits of an MJCF robot (its format has no velocity field)."""
    if kind != "mjcf":
        return
    joints = [model.names[j] for j in range(1, model.njoints)]
    effort = _actuated(source_spec)
    model.effortLimit = np.array([effort.get(n, np.inf) for n in joints])
    numeric = source_spec.numeric(VELOCITY_NUMERIC)
    if numeric is None or len(numeric.data) != model.nv:
        raise InvalidParameter(
            f"robot {desc.name!r}: MJCF {desc.source} has no velocity limits; valid: "
            f'<custom><numeric name="{VELOCITY_NUMERIC}" data="..."/></custom> with {model.nv} values [rad/s]')
    model.velocityLimit = np.array(numeric.data, dtype=float)


def _home(desc: RobotDescription, model: pin.Model, source_spec: mujoco.MjSpec) -> np.ndarray:
    if desc.home is not None:
        home = np.array(desc.home, dtype=float)
    else:
        key = source_spec.key("home")
        home = pin.neutral(model)
        if key is not None:
            compiled = source_spec.copy().compile()
            qpos = np.asarray(key.qpos, dtype=float)
            for k, j in enumerate(range(1, model.njoints)):
                jid = mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_JOINT, model.names[j])
                home[k] = qpos[compiled.jnt_qposadr[jid]]
    if home.shape != (model.nq,):
        raise InvalidParameter(f"robot {desc.name!r}: home has {home.size} values; valid: {model.nq}")
    return home


def _tool_placement(model: pin.Model, tool_frame: str, bodies: set[str]):
    """The body the tool frame is fixed to in the plant, and the frame's pose in it."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    fid = model.getFrameId(tool_frame)
    f = fid
    while model.frames[f].name not in bodies:
        if f == 0:
            raise InvalidParameter(f"tool frame {tool_frame!r} is attached to no body of the plant")
        f = model.frames[f].parentFrame
    rel = data.oMf[f].actInv(data.oMf[fid])
    return model.frames[f].name, rel.translation.copy(), pin.Quaternion(rel.rotation).coeffs()[[3, 0, 1, 2]]


@functools.cache
def _load(desc: RobotDescription) -> LoadedRobot:
    path = Path(desc.source)
    kind = _kind(path)
    full = _pin_model(path, kind)
    source_spec = _source_spec(desc, kind)
    locked = dict(desc.locked)
    if kind == "mjcf" and desc.plant is None:
        actuated = _actuated(source_spec)
        if actuated:  # the joints the file does not actuate are held at 0
            locked.update({j.name: 0.0 for j in source_spec.joints if j.name not in actuated and j.name not in locked})
    model = _reduce(desc, full, locked)
    if not model.existFrame(desc.tool_frame):
        raise InvalidParameter(f"robot {desc.name!r}: no frame {desc.tool_frame!r}; valid frames include "
                               f"{_frame_names(model)}")
    if desc.armature is not None:
        if len(desc.armature) != model.nv:
            raise InvalidParameter(f"robot {desc.name!r}: {len(desc.armature)} armature values; valid: {model.nv}")
        model.armature = np.array(desc.armature, dtype=float)
    if desc.deceleration is not None and not (len(desc.deceleration) == model.nv
                                              and all(b > 0 for b in desc.deceleration)):
        raise InvalidParameter(f"robot {desc.name!r}: deceleration {list(desc.deceleration)}; valid: {model.nv} "
                               "values > 0 [1/s]")
    _mjcf_limits(desc, model, source_spec, kind)
    for label, v in (("effort", model.effortLimit), ("velocity", model.velocityLimit)):
        if not np.all(np.isfinite(v) & (v > 0)):
            raise InvalidParameter(f"robot {desc.name!r}: {label} limits {np.round(v, 4).tolist()}; valid: "
                                   "finite and > 0 for every controlled joint")
    home = _home(desc, model, source_spec)
    joints = tuple(model.names[j] for j in range(1, model.njoints))
    all_joints = [j.name for j in source_spec.joints]
    plant_locked = {n: v for n, v in locked.items() if n in all_joints}

    def build_spec():
        spec = _source_spec(desc, kind)
        body, pos, quat = _tool_placement(model, desc.tool_frame, {b.name for b in spec.bodies})
        return normalise(spec, joints=joints, locked=plant_locked, armature=np.array(model.armature),
                         effort=np.array(model.effortLimit), tool_body=body, tool_pos=pos, tool_quat=quat,
                         home=home)

    spec, link_geoms = build_spec()
    loaded = LoadedRobot(desc, model, home, link_geoms, build_spec)
    worst = check_agreement(loaded)
    name, value = max(worst.items(), key=lambda kv: kv[1])
    if not value <= AGREEMENT_TOL:
        raise InvalidParameter(f"robot {desc.name!r}: Pinocchio and MuJoCo disagree on {name} by {value:.3g} "
                               f"relative; valid: at most {AGREEMENT_TOL:g}")
    return loaded


# -- agreement -------------------------------------------------------------------------------

def random_states(loaded: LoadedRobot, n_states: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n_states`` joint positions inside the ranges (clipped to ±π) [rad] and speeds within
    the velocity limits [rad/s], drawn with ``seed``."""
    model = loaded._model
    rng = np.random.default_rng(seed)
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    vmax = np.where(np.isfinite(model.velocityLimit), model.velocityLimit, _CHECK_SPEED)
    return rng.uniform(lo, hi, (n_states, model.nq)), rng.uniform(-vmax, vmax, (n_states, model.nv))


def check_agreement(loaded: LoadedRobot, n_states: int = 5, seed: int = 0) -> dict[str, float]:
    """Largest relative disagreement between Pinocchio and MuJoCo over random states.

    For each quantity, max over states of the largest absolute difference, divided by the
    largest magnitude Pinocchio gives it over the states: ``tool_position`` (site_xpos vs
    oMf), ``tool_orientation`` (site_xmat vs oMf, rotation matrices), ``mass_matrix``
    (mj_fullM vs CRBA with armature), ``bias`` (qfrc_bias vs RNEA(q, q̇, 0): Coriolis,
    centrifugal and gravity torques).
    """
    model = loaded._model
    data = model.createData()
    mj = loaded.plant_spec().compile()
    md = mujoco.MjData(mj)
    site = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
    fid = model.getFrameId(loaded.tool_frame)
    zero = np.zeros(model.nv)
    Mmj = np.zeros((mj.nv, mj.nv))
    diffs = {k: [0.0, 0.0] for k in ("tool_position", "tool_orientation", "mass_matrix", "bias")}
    for q, dq in zip(*random_states(loaded, n_states, seed)):
        md.qpos[:], md.qvel[:] = q, dq
        mujoco.mj_forward(mj, md)
        mujoco.mj_fullM(mj, md, Mmj)
        pin.framesForwardKinematics(model, data, q)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        pairs = {
            "tool_position": (md.site_xpos[site], data.oMf[fid].translation),
            "tool_orientation": (md.site_xmat[site].reshape(3, 3), data.oMf[fid].rotation),
            "mass_matrix": (Mmj, M),
            "bias": (md.qfrc_bias, pin.rnea(model, data, q, dq, zero)),
        }
        for k, (a, b) in pairs.items():
            diffs[k][0] = max(diffs[k][0], float(np.max(np.abs(a - b))))
            diffs[k][1] = max(diffs[k][1], float(np.max(np.abs(b))))
    return {k: d / scale if scale > 0 else d for k, (d, scale) in diffs.items()}


# -- registry ---------------------------------------------------------------------------------

#: Registered robots: name → factory returning its :class:`RobotDescription`.
ROBOTS: Registry[RobotDescription] = Registry("robot")


class _Describes:
    """A registry factory returning one description."""

    def __init__(self, desc: RobotDescription):
        self.desc = desc

    def __call__(self) -> RobotDescription:
        return self.desc


def register_robot(desc: RobotDescription, replace: bool = False) -> RobotDescription:
    """Register ``desc`` under ``desc.name``. Another description under a taken name needs
    ``replace=True`` (ValueError otherwise); the same description again is a no-op."""
    if desc.name in ROBOTS and not replace and ROBOTS.get(desc.name)() != desc:
        raise ValueError(f"robot {desc.name!r} is already registered with another description; "
                         "pass replace=True to replace it")
    ROBOTS.register(desc.name, replace=True)(_Describes(desc))
    return desc


def robot_names() -> list[str]:
    return ROBOTS.names()


def robot_description(name_or_path: str, tool_frame: str | None = None) -> RobotDescription:
    """The description of a registered robot, or of a ``.urdf``/``.xml`` file (its tool frame:
    ``tool_frame``, by default ``tool``), loaded once to check it (InvalidParameter, one line,
    on anything wrong)."""
    text = str(name_or_path)
    if text in ROBOTS:
        desc = ROBOTS.get(text)()
        if tool_frame is not None:
            desc = replace(desc, tool_frame=tool_frame)
    elif text.lower().endswith((".urdf", ".xml")) or Path(text).is_file():
        path = Path(text).expanduser().resolve()
        _kind(path)
        desc = RobotDescription(name=path.stem, source=str(path), tool_frame=tool_frame or TOOL_SITE)
    else:
        err = UnknownName("robot", text, robot_names())
        err.args = (f"unknown robot {text!r}; valid: {', '.join(robot_names())}, or a path to a .urdf or "
                    ".xml (MJCF) file",)
        raise err
    desc.load()
    return desc


def _erd(relative: str) -> str:
    return str(example_robot_data_share() / "robots" / relative)


register_robot(RobotDescription(
    name="puma560_planar", source=str(MODELS_DIR / "puma560_planar.urdf"), tool_frame="tool",
    plant=str(MODELS_DIR / "puma560_planar.xml"), armature=P.ARMATURE, home=P.HOME,
    deceleration=P.DECELERATION,
    summary="the thesis's planar PUMA 560: joints 2, 3, 5 (joints 1, 4, 6 locked at 0), x-z plane"))
register_robot(RobotDescription(
    name="puma560_planar_thesis", source=str(MODELS_DIR / "puma560_planar_thesis.urdf"), tool_frame="tool",
    plant=str(MODELS_DIR / "puma560_planar_thesis.xml"), armature=P.ARMATURE, home=P.HOME,
    deceleration=P.DECELERATION,
    summary="the planar PUMA 560 in the thesis's own geometry: a3 = -0.0203 m, d4 = 0.4331 m, L = 0.0563 m"))
register_robot(RobotDescription(
    name="puma560", source=str(MODELS_DIR / "puma560.urdf"), tool_frame="tool",
    plant=str(MODELS_DIR / "puma560.xml"), armature=P.FULL_ARMATURE, home=P.FULL_HOME,
    deceleration=P.FULL_DECELERATION,
    summary="PUMA 560, six joints (Corke & Armstrong-Hélouvry 1994), tool 0.20 m beyond the flange"))
register_robot(RobotDescription(
    name="panda", source=_erd("panda_description/urdf/panda.urdf"), tool_frame="panda_hand_tcp",
    locked=(("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)),
    home=(0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4),
    summary="Franka Emika Panda, 7 joints, fingers locked closed, tool at the TCP; home: the ready pose"))
register_robot(RobotDescription(
    name="ur5", source=_erd("ur_description/urdf/ur5_robot.urdf"), tool_frame="tool0",
    home=(0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0),
    summary="Universal Robots UR5, 6 joints, tool at tool0 (the flange); home: elbow up, wrist down"))
register_robot(RobotDescription(
    name="xarm7", source=_erd("xarm_description/urdf/xarm7.urdf"), tool_frame="link_eef",
    home=(0.0, 0.3, 0.0, 1.2, 0.0, 0.9, 0.0),
    summary="UFACTORY xArm 7, 7 joints, tool at link_eef; home: elbow and wrist bent"))
