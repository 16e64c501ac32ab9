r"""Named scenarios: a documented parameter tree per run, validated before anything runs.

A scenario is a name, a one-line summary, a documentation paragraph, the parameters it
changes from :data:`DEFAULTS` and the metric that shows its phenomenon (``key_metric``).
:func:`resolve_params` merges defaults, the scenario's parameters and the user's dotted
overrides (``trajectory.radius=0.1``; values parsed as JSON where possible), checks
every value and the geometry (reach, joint limits, obstacle), and projects the seed
configuration onto the circle's start point. :func:`run_scenario` then simulates it.

Every problem raises :class:`~puma_redundancy.errors.InvalidParameter` with one line
naming what was wrong and what is valid, before any simulation step.
"""

from __future__ import annotations

import copy
import inspect
import json
import math
import operator
from dataclasses import dataclass

import numpy as np

from ...robot import puma560 as P
from ...errors import InvalidParameter
from ...registry import Registry
from ...analysis.metrics import compute_metrics
from ...control.loop import Payload, run
from ...control.trajectory import HeldOrientation, TrapezoidalCircle
from ...numerics.distance import link_clearances
from ...resolvers import RESOLVERS, Resolver, make_resolver
from ...robot.description import robot_description
from ...robot.model import RobotModel
from ...robot.plant import SHAPE_KEYS, SHAPES, Obstacle, Plant
from ...robot.task import TASK_KINDS, Task
from ..thesis import thesis_row

# --------------------------------------------------------------------------------------
# The default parameter tree. Every run starts from it; each value is explained here.
# --------------------------------------------------------------------------------------

#: The nominal circle (chapter II and the drift/obstacle baselines): radius 0.15 m,
#: centre (0.6681, −0.2323) m, in front of and below the shoulder (x ∈ [0.52, 0.82] m,
#: z ∈ [−0.38, −0.08] m), started at its +x point counter-clockwise. Centre = x(seed) −
#: R·(1, 0), so the seed is on the start point. Chosen by a search over elbow-up postures
#: as one of the few where pinv, svd *and* the inertia-weighted inverse all stay inside
#: every position and velocity limit (the weighted inverse moves the light wrist a lot):
#: q̇ peaks at 0.87 rad/s (limit 2), τ at 43 / 6.5 / 0.4 N m, q2 at 208° (limit 225°).
NOMINAL_CENTER = [0.6681, -0.2323]
NOMINAL_RADIUS = 0.15
#: Seed [deg]: upper arm 30° above the horizontal, forearm 45° below it, last link 40°
#: below it (elbow up); every joint inside its range.
NOMINAL_SEED_DEG = [-30.0, 165.0, -5.0]

#: The thesis's robot; another robot (``robot=NAME_OR_PATH``) starts from its own
#: defaults (:data:`OTHER_ROBOT_DEFAULTS`).
PLANAR_ROBOT = "puma560_planar"

DEFAULTS: dict = {
    "robot": PLANAR_ROBOT,  # a registered robot (puma-scenario --list-robots) or a .xml/.urdf path
    # The task: its kind (robot.task), the tool frame (null: the robot's), the tool axis of
    # a position_axis task.
    "task": {"kind": "planar", "frame": None, "axis": "z"},
    "trajectory": {
        "center": NOMINAL_CENTER,  # [m] (x, z), see NOMINAL_CENTER; 3-D tasks: (x, y, z) or null
        "normal": None,  # 3-D circles: the plane's normal, null: (0, 0, 1) (horizontal)
        "radius": NOMINAL_RADIUS,  # [m]
        "period": 4.0,  # [s] per revolution: the thesis's 4 s (annex A, ch. VI)
        "revolutions": 1,  # the thesis's tracking tests are one revolution (4 for cyclicity)
        "accel_time": 1.0,  # [s] not in the thesis: ramps of a quarter period, a plateau of half
        "start_angle_deg": 0.0,  # [deg] start at the circle's +x point
        "direction": 1,  # +1 counter-clockwise in (x, z)
    },
    # The seed of the start configuration [deg]; the run starts at the configuration
    # nearest it that puts the tool on the circle's start point (see project_seed).
    # check_limits: refuse a start outside the joint ranges; false only where the phenomenon
    # itself lies outside them (singularity_pinv: the folded wrist needs q3 ≈ 183°).
    "initial": {"q_deg": NOMINAL_SEED_DEG, "check_limits": True},
    "obstacle": None,  # or {"center": [x, z] m, "radius": m} (3-D: [x, y, z], + shape, size, quat); see DEFAULT_OBSTACLE_RADIUS
    "payload": {
        "mass": 0.0,  # [kg] none by default; the thesis's test uses 27 kg
        "time": 2.0,  # [s] when it is attached: the thesis's 2 s
        # "offset": [m] (x, y, z) of the mass from the tool point in the tool frame; absent
        # or null: at the tool point. The thesis's placement, 2.9 mm from the wrist centre
        # along the last link, is (0, 0, THESIS_PAYLOAD_R6 − L) (its ΔA terms, ch. III).
    },
    "sim": {
        "dt": 0.001,  # [s] a 1 kHz control loop and plant step
        "duration": None,  # [s] None: the trajectory's duration (period × revolutions)
    },
    # Task PD gains: natural frequency ωn = sqrt(kp) = 20 rad/s, critically damped
    # (kv = 2 ωn): fast against the 4 s circle, slow against the loop (ωn dt = 0.02 rad).
    "controller": {"kp": 400.0, "kv": 40.0, "kp_orientation": None, "kv_orientation": None},
    "resolver": "pinv",  # the thesis's baseline: the Moore–Penrose pseudo-inverse
    "resolver_params": {},  # passed to make_resolver(resolver, **resolver_params)
}

#: What a run on another robot than the planar PUMA starts from (unless given): a 3-D
#: position task, a horizontal circle of 10 cm (small against any arm's reach, large
#: against its tracking error) through the tool point at the robot's home posture (centre
#: null: c = p_home − R (cos θ0 u + sin θ0 v), so the home posture is on the start point),
#: the home posture as seed, no obstacle (the scenario's is in the planar arm's plane).
OTHER_ROBOT_DEFAULTS = {"task.kind": "position", "trajectory.center": None, "trajectory.normal": None,
                        "trajectory.radius": 0.1, "initial.q_deg": None, "obstacle": None}

#: Path points checked for reach on a robot other than the planar PUMA: the start
#: configuration is carried around the circle by IK, one point every 5°.
REACH_POINTS = 72

#: Radius [m] of an obstacle created by setting only ``obstacle.center``: the 8 cm of the
#: obstacle_pinv scenario, of the order of the links' capsule radii (0.03–0.06 m) and
#: small against the 0.43 m links, so the self-motion can go around it.
DEFAULT_OBSTACLE_RADIUS = 0.08

#: Reach of the planar arm [m] from the shoulder: a2 + |(a3, d4)| + L.
REACH = P.A2 + math.hypot(P.A3, P.D4) + P.TOOL_LENGTH
#: A circle must stay this far [m] inside the reach: at the boundary the arm is fully
#: stretched, singular, and no resolver can track a circle touching it. Kept small (5 mm)
#: so that circles passing near the stretched arm stay allowed: the nominal circle's
#: farthest point is 9 mm inside, and the singularity scenario needs to come close.
REACH_MARGIN = 0.005

#: Most steps a run may take: its record keeps ≈ :data:`RECORD_BYTES_PER_STEP` bytes per
#: step (q, q̇, q̈, τ commanded and applied, tool and reference positions, clearances,
#: diagnostics), so 10 million steps (10,000 s at 1 kHz) stay near 2 GiB.
MAX_STEPS = 10_000_000
RECORD_BYTES_PER_STEP = 8 * 30

#: Start-point projection: Gauss–Newton with minimum-norm steps, stopped below
#: IK_TOL [m] (far below the ≈1e-5 m tracking error of the loop) or after IK_ITERS.
IK_TOL = 1e-9
IK_ITERS = 100

# --------------------------------------------------------------------------------------
# Value checks: each returns the normalised value or raises with "KEY must be ..., got ...".
# --------------------------------------------------------------------------------------


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _bad(key, what, v):
    shown = json.dumps(v) if _jsonable(v) else repr(v)
    raise InvalidParameter(f"{key} must be {what}, got {shown}")


def _jsonable(v) -> bool:
    try:
        json.dumps(v, allow_nan=False)
        return True
    except (TypeError, ValueError):
        return False


def _num(key, v):
    return float(v) if _is_num(v) else _bad(key, "a finite number", v)


def _positive(key, v):
    return float(v) if _is_num(v) and v > 0 else _bad(key, "a number > 0", v)


def _nonneg(key, v):
    return float(v) if _is_num(v) and v >= 0 else _bad(key, "a number >= 0", v)


def _positive_or_null(key, v):
    return None if v is None else (float(v) if _is_num(v) and v > 0 else _bad(key, "a number > 0 or null", v))


def _posint(key, v):
    ok = isinstance(v, int) and not isinstance(v, bool) and v >= 1
    return v if ok else _bad(key, "a positive integer", v)


def _sign(key, v):
    return v if v in (1, -1) and not isinstance(v, bool) else _bad(key, "1 or -1", v)


def _vector(*sizes, null=False):
    what = " or ".join(str(n) for n in sizes)

    def check(key, v):
        if v is None and null:
            return None
        if isinstance(v, (list, tuple)) and (not sizes or len(v) in sizes) and v and all(_is_num(a) for a in v):
            return [float(a) for a in v]
        count = f"{what} " if sizes else ""
        return _bad(key, f"a list of {count}finite numbers" + (" or null" if null else ""), v)

    return check


def _choice(options):
    def check(key, v):
        return v if v in options else _bad(key, "one of " + ", ".join(options), v)

    return check


def _nonneg_or_null(key, v):
    return None if v is None else (float(v) if _is_num(v) and v >= 0 else _bad(key, "a number >= 0 or null", v))


def _name_or_null(key, v):
    return None if v is None else _name(key, v)


def _bool(key, v):
    return v if isinstance(v, bool) else _bad(key, "true or false", v)


def _name(key, v):
    return v if isinstance(v, str) and v else _bad(key, "a name (string)", v)


#: The settable leaves of the tree and their checks.
LEAVES = {
    "robot": _name,
    "task.kind": _choice(TASK_KINDS),
    "task.frame": None,  # set below (needs _name_or_null)
    "task.axis": _choice(("x", "y", "z")),
    "trajectory.center": _vector(2, 3, null=True),
    "trajectory.normal": _vector(3, null=True),
    "trajectory.radius": _positive,
    "trajectory.period": _positive,
    "trajectory.revolutions": _posint,
    "trajectory.accel_time": _positive,
    "trajectory.start_angle_deg": _num,
    "trajectory.direction": _sign,
    "initial.q_deg": _vector(null=True),
    "initial.check_limits": _bool,
    "obstacle.center": _vector(2, 3),
    "obstacle.radius": _positive,
    "obstacle.shape": _choice(SHAPES),
    "obstacle.size": _vector(1, 3),
    "obstacle.quat": _vector(4),
    "payload.mass": _nonneg,
    "payload.time": _nonneg,
    "payload.offset": _vector(3, null=True),
    "sim.dt": _positive,
    "sim.duration": _positive_or_null,
    "controller.kp": _nonneg,
    "controller.kv": _nonneg,
    "controller.kp_orientation": None,  # set below (needs _nonneg_or_null)
    "controller.kv_orientation": None,
    "resolver": _name,
}
LEAVES["task.frame"] = _name_or_null
LEAVES["controller.kp_orientation"] = LEAVES["controller.kv_orientation"] = _nonneg_or_null
#: What each settable leaf is, with its unit (``--help`` lists them with their defaults).
KEY_HELP = {
    "robot": "registered robot name or a robot file (.xml MJCF, .urdf)",
    "task.kind": "planar (x, z), position (3-D), pose (6-D) or position_axis (5-D)",
    "task.frame": "tool frame of the controller's model; null: the robot's",
    "task.axis": "the tool axis a position_axis task points (x, y or z of the tool frame)",
    "trajectory.center": "circle centre [m]: (x, z) planar, (x, y, z) otherwise; null: through the seed's tool point",
    "trajectory.normal": "3-D circle's plane normal; null: (0, 0, 1)",
    "trajectory.radius": "circle radius [m]",
    "trajectory.period": "duration of one revolution [s]",
    "trajectory.revolutions": "revolutions, back to back",
    "trajectory.accel_time": "acceleration (and deceleration) phase of the velocity law [s]",
    "trajectory.start_angle_deg": "where on the circle the tool starts [deg]",
    "trajectory.direction": "+1 counter-clockwise in (x, z), -1 clockwise",
    "initial.q_deg": "seed of the start configuration [deg] (projected onto the start point); null: home",
    "initial.check_limits": "refuse a start outside the joint ranges",
    "obstacle.center": "centre [m]: (x, z) a cylinder (planar), (x, y, z) a sphere; setting it alone adds one",
    "obstacle.radius": "obstacle radius [m] (sphere, capsule, cylinder; a box has none)",
    "obstacle.shape": "3-D obstacle: sphere (default), capsule, cylinder or box",
    "obstacle.size": "3-D obstacle: half-length [m] of a capsule or cylinder, half-extents [m] (3) of a box",
    "obstacle.quat": "3-D obstacle's orientation (w, x, y, z); default identity (a vertical capsule, a box on the world axes)",
    "payload.mass": "point mass at the tool [kg]",
    "payload.time": "when the payload is attached [s]",
    "payload.offset": "the mass's position from the tool point in the tool frame [m] (x, y, z); null: at the tool",
    "sim.dt": "control and plant step [s]",
    "sim.duration": "run length [s]; null: the trajectory's",
    "controller.kp": "task position gain [1/s²]",
    "controller.kv": "task velocity gain [1/s]",
    "controller.kp_orientation": "gain of the orientation coordinates [1/s²]; null: controller.kp",
    "controller.kv_orientation": "velocity gain of the orientation coordinates [1/s]; null: controller.kv",
    "resolver": "registered resolver name (--list-resolvers)",
}
assert set(KEY_HELP) == set(LEAVES)


def key_listing() -> str:
    """The settable keys, one per line, with their defaults and units."""
    lines = []
    for key in LEAVES:
        group, _, leaf = key.rpartition(".")
        node = DEFAULTS if not group else (DEFAULTS[group] or {})
        default = node.get(leaf, DEFAULT_OBSTACLE_RADIUS if key == "obstacle.radius" else None)
        lines.append(f"  {key:<28} {KEY_HELP[key]} (default {json.dumps(default)})")
    lines.append(f"  {'resolver_params.NAME':<28} a parameter of the resolver (--list-resolvers), as JSON")
    return "\n".join(lines)


#: Keys that are not leaves: the whole obstacle (null or {center, radius}), the whole
#: resolver_params dict, and any resolver_params.NAME (checked by the resolver itself).
VALID_KEYS = sorted([*LEAVES, "obstacle", "resolver_params", "resolver_params.NAME"])

# --------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------


def parse_value(text: str, key: str = "value"):
    """A value as JSON if it parses (numbers, lists, null, true/false, objects), else the
    string itself (``resolver=pinv``). JSON's NaN and Infinity are rejected."""

    def non_finite(c):
        raise InvalidParameter(f"{key} must be finite, got {c}")

    try:
        return json.loads(text, parse_constant=non_finite)
    except json.JSONDecodeError:
        return text


def parse_overrides(items) -> list[tuple[str, object]]:
    """``["KEY=VALUE", ...]`` (or a mapping KEY → value, or (KEY, value) pairs) to pairs."""
    if isinstance(items, dict):
        return list(items.items())
    out = []
    for item in items:
        if isinstance(item, tuple):
            out.append(item)
            continue
        key, sep, text = str(item).partition("=")
        if not sep or not key.strip():
            raise InvalidParameter(
                f"malformed override {item!r}: expected KEY=VALUE, e.g. trajectory.radius=0.1")
        out.append((key.strip(), parse_value(text.strip(), key.strip())))
    return out


def apply_override(tree: dict, key: str, value) -> None:
    """Set ``key`` (dotted) in ``tree`` after checking it; see :data:`VALID_KEYS`."""
    if key in LEAVES:
        group, _, leaf = key.rpartition(".")
        checked = LEAVES[key](key, value)
        if not group:
            tree[leaf] = checked
            return
        if group and group not in tree:  # a tree from before the key existed
            tree[group] = copy.deepcopy(DEFAULTS[group])
        if group == "obstacle" and tree["obstacle"] is None:
            tree["obstacle"] = {"center": None, "radius": DEFAULT_OBSTACLE_RADIUS}
        tree[group][leaf] = checked
    elif key == "obstacle":
        if value is None:
            tree["obstacle"] = None
            return
        if not (isinstance(value, dict) and {"center", "radius"} <= set(value) <= {"center", "radius", *SHAPE_KEYS}):
            _bad("obstacle", 'null or {"center": [x, z], "radius": r} (a 3-D one may add shape, size, quat)', value)
        tree["obstacle"] = {k: LEAVES[f"obstacle.{k}"](f"obstacle.{k}", value[k])
                            for k in ("center", "radius", *SHAPE_KEYS) if k in value}
    elif key == "resolver_params":
        if not isinstance(value, dict) or not _jsonable(value):
            _bad(key, "a JSON object of resolver parameters", value)
        tree["resolver_params"] = copy.deepcopy(value)
    elif key.startswith("resolver_params.") and len(key) > len("resolver_params."):
        if not _jsonable(value):
            _bad(key, "a JSON value", value)
        tree["resolver_params"][key[len("resolver_params."):]] = value
    else:
        raise InvalidParameter(f"unknown key {key!r}; valid: {', '.join(VALID_KEYS)}")


# --------------------------------------------------------------------------------------
# Scenarios
# --------------------------------------------------------------------------------------

_OPS = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}


@dataclass(frozen=True)
class Scenario:
    """A named run.

    Attributes:
        name, summary, doc: registry name, one line, one paragraph (what it shows, why
            these parameters).
        params: dotted overrides of :data:`DEFAULTS` (the scenario's own values).
        key_metric: (metric, op, threshold) that shows the phenomenon, e.g.
            ``("q_limit_violation_rad", ">", 0.0)``; ``metric[i]`` picks joint i of a
            per-joint metric (or row i of a per-revolution one; ``[-1]`` the last), and a
            list metric is reduced by the max of its absolute values.
        thesis_row: (table, row) of :data:`puma_redundancy.app.thesis.TABLES` this scenario
            reproduces, for the thesis-vs-ours report; None for methods beyond the thesis
            and for the baselines.
    """

    name: str
    summary: str
    doc: str
    params: dict
    key_metric: tuple[str, str, float]
    thesis_row: tuple[str, str] | None = None

    def __post_init__(self):
        if self.thesis_row is not None:

            thesis_row(*self.thesis_row)  # a typo fails at import, naming the valid rows


SCENARIOS: Registry = Registry("scenario")


def register_scenario(s: Scenario, replace: bool = False) -> Scenario:
    """Register ``s`` under its name; a name taken by a different scenario raises
    ValueError unless ``replace`` (the same scenario registered again is accepted)."""
    if s.name in SCENARIOS and not replace and get_scenario(s.name) != s:
        raise ValueError(f"scenario {s.name!r} is already registered; pass replace=True to replace it")
    SCENARIOS.register(s.name, replace=True)(lambda: s)
    return s


def get_scenario(name: str) -> Scenario:
    return SCENARIOS.get(name)()


def key_metric_value(scenario: Scenario, metrics: dict):
    """The value the scenario's phenomenon check compares (None if not available)."""
    name = scenario.key_metric[0]
    index = None
    if name.endswith("]"):
        name, _, idx = name[:-1].partition("[")
        index = int(idx)
    v = metrics.get(name)
    if v is not None and index is not None:  # a negative index counts from the end
        v = v[index] if -len(v) <= index < len(v) else None  # e.g. a run cut short
    if isinstance(v, list):
        flat = [abs(a) for a in np.ravel(np.array(v, dtype=float)) if np.isfinite(a)]
        v = max(flat) if flat else None
    return v


def check_phenomenon(scenario: Scenario, metrics: dict) -> tuple[bool, str]:
    """(shown, one-line text) for the scenario's key metric."""
    metric, op, threshold = scenario.key_metric
    v = key_metric_value(scenario, metrics)
    if v is None:
        return False, f"{metric} not available: phenomenon not shown"
    shown = bool(_OPS[op](v, threshold))
    return shown, f"{metric} = {v:.6g} {op} {threshold:g}: {'shown' if shown else 'NOT shown'}"


# --------------------------------------------------------------------------------------
# Resolution and run
# --------------------------------------------------------------------------------------


def project_seed(model, seed_rad, target) -> tuple[np.ndarray, float, int]:
    """Nearest configuration to ``seed_rad`` with the tool at ``target`` [m]: Gauss–Newton
    from the seed with minimum-norm steps Δq = J⁺ (target − x(q)) (each step the least
    joint motion that removes the linearised error). Returns (q, residual [m], iterations)."""
    q = np.array(seed_rad, dtype=float)
    for it in range(IK_ITERS + 1):
        e = np.asarray(target) - model.task_coordinates(q)
        if np.linalg.norm(e) < IK_TOL:
            return q, float(np.linalg.norm(e)), it
        q = q + np.linalg.pinv(model.jacobian(q)) @ e
    return q, float(np.linalg.norm(e)), IK_ITERS


def _check_limits(model, q, what):
    for i, (v, lo, hi) in enumerate(zip(q, model.q_min, model.q_max)):
        if not lo <= v <= hi:
            raise InvalidParameter(
                f"{what} is outside the joint limits: q{i + 1} = {np.rad2deg(v):.2f} deg not in "
                f"[{np.rad2deg(lo):.1f}, {np.rad2deg(hi):.1f}] deg"
            )


def pass_obstacle(tree: dict) -> None:
    """An obstacle-aware resolver (its factory takes an ``obstacle`` parameter) is told the
    scenario's obstacle (None when there is none) unless ``resolver_params.obstacle`` is set;
    it is written into the resolved ``resolver_params``, so the JSON shows what the
    controller knew. A resolver that takes a ``robot`` (one that reads the robot's files:
    the peers, the 3-D obstacle distances) is told the run's, off the planar PUMA or with a
    3-D obstacle. Other resolvers are left alone."""
    takes = inspect.signature(RESOLVERS.get(tree["resolver"])).parameters
    if "obstacle" in takes and "obstacle" not in tree["resolver_params"]:
        tree["resolver_params"]["obstacle"] = copy.deepcopy(tree["obstacle"])
    obstacle = tree["resolver_params"].get("obstacle")
    spatial = obstacle is not None and len(obstacle["center"]) == 3
    if "robot" in takes and (spatial or tree["robot"] != PLANAR_ROBOT) and "robot" not in tree["resolver_params"]:
        tree["resolver_params"]["robot"] = tree["robot"]


def _check_start_clear(model, q0, obs, loaded) -> None:
    """The arm must not start inside the obstacle (MuJoCo would push it apart at t = 0):
    the planar arm's exact link distances, the plant's geometry for any other."""
    if len(obs["center"]) == 2:
        clear = link_clearances(model, q0, obs["center"], obs["radius"])
        names = loaded.link_geoms
    else:
        plant = Plant(Obstacle.from_params(obs), robot=loaded, task=model.task)
        plant.reset(q0)
        clear, names = plant.clearances(), plant.link_geoms
    i = int(np.argmin(clear))
    if clear[i] < 0:
        raise InvalidParameter(
            f"obstacle overlaps the arm at the start configuration: link {names[i]} is "
            f"{-clear[i] * 1e3:.1f} mm inside it at q0 = {np.rad2deg(q0).round(2).tolist()} deg; valid: an "
            f"obstacle clear of the start pose (move obstacle.center, or the start with "
            f"trajectory.start_angle_deg)")


def _rebase_robot(tree: dict, robot: str, given) -> None:
    """Moving a tree to another robot: the path, seed, task kind and obstacle belong to
    the robot they were chosen for, so those not ``given`` take the new robot's defaults
    (the planar PUMA's of :data:`DEFAULTS`, :data:`OTHER_ROBOT_DEFAULTS` for any other)."""
    if robot == tree["robot"]:
        return
    base = {"task.kind": "planar", "trajectory.center": NOMINAL_CENTER, "trajectory.normal": None,
            "trajectory.radius": NOMINAL_RADIUS, "initial.q_deg": NOMINAL_SEED_DEG, "obstacle": None} \
        if robot == PLANAR_ROBOT else OTHER_ROBOT_DEFAULTS
    for key, value in base.items():
        if key not in given:
            apply_override(tree, key, copy.deepcopy(value))


def resolve_params(name: str, overrides=()) -> dict:
    """The fully resolved, checked, JSON-able parameter tree of scenario ``name`` with
    ``overrides``; ``initial.q0_deg`` is the projected start configuration. An override of
    ``resolver`` by another resolver drops the scenario's ``resolver_params`` (they are
    its own resolver's); give the new resolver's as ``resolver_params.NAME`` overrides."""
    scenario = get_scenario(name)
    tree = copy.deepcopy(DEFAULTS)
    if "robot" in scenario.params:
        _rebase_robot(tree, scenario.params["robot"], scenario.params)
    for key, value in scenario.params.items():
        apply_override(tree, key, value)
    overrides = parse_overrides(overrides)
    seen: dict = {}
    for key, value in overrides:
        if key in seen:
            raise InvalidParameter(f"{key} is set twice ({json.dumps(seen[key])} and {json.dumps(value)}); "
                                   "valid: each key once")
        seen[key] = value
    if any(key == "resolver" and value != tree["resolver"] for key, value in overrides):
        tree["resolver_params"] = {}  # the scenario's parameters belong to its own resolver
    if "robot" in seen:
        _rebase_robot(tree, seen["robot"], seen)
    for key, value in overrides:
        apply_override(tree, key, value)
    return resolve_tree(tree)


def load_robot(tree: dict):
    """The run's loaded robot description (``robot``, ``task.frame``)."""
    return robot_description(tree["robot"], tree["task"]["frame"]).load()


def robot_model(tree: dict, loaded=None) -> RobotModel:
    """The controller's model of a resolved tree: its robot, tool frame and task (with the
    held orientation ``task.reference``)."""
    loaded = load_robot(tree) if loaded is None else loaded
    t = tree["task"]
    task = Task(t["kind"], reference=t.get("reference"), axis=t["axis"])
    return RobotModel(loaded.model, t["frame"] or loaded.tool_frame, task, deceleration=loaded.deceleration)


def trajectory_of(tree: dict, task: Task):
    """The desired path of a resolved tree: the circle, with the held orientation's
    coordinates appended for a task with orientation."""
    tr = tree["trajectory"]
    circle = TrapezoidalCircle(tuple(tr["center"]), tr["radius"], tr["period"], tr["revolutions"],
                               tr["accel_time"], math.radians(tr["start_angle_deg"]), tr["direction"],
                               None if tr.get("normal") is None else tuple(tr["normal"]))
    extra = task.m - task.position_dims
    return HeldOrientation(circle, extra) if extra else circle


def _check_planar_reach(tr) -> None:
    cx, cz = tr["center"]
    far = math.hypot(cx, cz) + tr["radius"]
    if far > REACH - REACH_MARGIN:
        raise InvalidParameter(
            f"circle out of reach: its farthest point is {far:.4f} m from the shoulder; valid: at most "
            f"{REACH - REACH_MARGIN:.4f} m (reach {REACH:.4f} m minus a {REACH_MARGIN:g} m margin)"
        )


def _check_path_reach(model, q0, path) -> None:
    """Carry q0 around the path by IK (:data:`REACH_POINTS` points): a point the tool
    cannot reach from the previous point's configuration is out of reach."""
    q = q0
    for k in range(1, REACH_POINTS + 1):
        t = path.duration * k / REACH_POINTS
        target = path(t).x
        q, residual, _ = project_seed(model, q, target)
        if not residual < IK_TOL * 1e3:
            p = np.asarray(target)[:model.task.position_dims]
            raise InvalidParameter(
                f"circle out of reach: the tool cannot follow it to {p.round(4).tolist()} m (t = {t:.3g} s; "
                f"IK residual {residual:.3g} m from the previous point's configuration); valid: a circle "
                f"inside the robot's workspace (move trajectory.center, or reduce trajectory.radius)")


def resolve_tree(tree: dict, resolver=None) -> dict:
    """Check a parameter tree built from :data:`DEFAULTS` by :func:`apply_override` and
    project its start configuration (``initial.q0_deg``); the tree, completed. ``resolver``
    (a Resolver instance) stands for ``tree["resolver"]`` where given. The one path of
    :func:`resolve_params` (named scenarios) and :func:`simulate` (objects)."""
    tr, obs, sim = tree["trajectory"], tree["obstacle"], tree["sim"]
    if tr["accel_time"] > tr["period"] / 2:
        raise InvalidParameter(f"trajectory.accel_time must be in (0, period/2 = {tr['period'] / 2:g}] s, "
                               f"got {tr['accel_time']:g}")
    duration = sim["duration"] if sim["duration"] is not None else tr["period"] * tr["revolutions"]
    if duration < sim["dt"]:
        raise InvalidParameter(
            f"sim.duration must be at least one step (sim.dt = {sim['dt']:g} s), got {duration:g}")
    if duration / sim["dt"] > MAX_STEPS:
        raise InvalidParameter(
            f"the run would take {duration / sim['dt']:.3g} steps (sim.duration {duration:g} s / sim.dt "
            f"{sim['dt']:g} s); valid: at most {MAX_STEPS:,} steps, whose record takes about "
            f"{MAX_STEPS * RECORD_BYTES_PER_STEP / 2**30:.1f} GiB")
    loaded = load_robot(tree)
    tree["task"]["frame"] = tree["task"]["frame"] or loaded.tool_frame
    tree["task"]["reference"] = None
    model = robot_model(tree, loaded)
    kind, n = tree["task"]["kind"], model.nq
    if n < model.m:
        raise InvalidParameter(
            f"task.kind {kind} needs {model.m} coordinates and robot {tree['robot']} has {n} joints; valid: a task of "
            f"at most {n} coordinates (" + ", ".join(f"{k}: {Task(k).m}" for k in TASK_KINDS) + ")")
    dims = model.task.position_dims
    seed_deg = tree["initial"]["q_deg"]
    if seed_deg is None:
        seed = np.array(loaded.home, dtype=float)
    elif len(seed_deg) != n:
        raise InvalidParameter(f"initial.q_deg must have {n} values (the joints of {tree['robot']}), got {len(seed_deg)}")
    else:
        seed = np.deg2rad(seed_deg)
    if kind in ("pose", "position_axis"):  # the orientation held: the seed's
        tree["task"]["reference"] = model.frame_pose(seed)[1].tolist()
        model = robot_model(tree, loaded)
    th = math.radians(tr["start_angle_deg"])
    if tr["center"] is None:  # the circle through the seed's tool point
        probe = TrapezoidalCircle(tuple([0.0] * dims), tr["radius"], normal=tr.get("normal"))
        u, v = probe.plane_axes()
        p = model.task_coordinates(seed)[:dims]
        tr["center"] = (p - tr["radius"] * (math.cos(th) * u + math.sin(th) * v)).tolist()
    if len(tr["center"]) != dims:
        raise InvalidParameter(f"trajectory.center must have {dims} coordinates for a {kind} task, got "
                               f"{len(tr['center'])}; valid: (x, z) for planar, (x, y, z) otherwise")
    if tr.get("normal") is not None and dims != 3:
        raise InvalidParameter("trajectory.normal applies to a 3-D circle (task.kind position, pose or "
                               "position_axis); valid: null for a planar task")
    if tree["robot"] == PLANAR_ROBOT and kind == "planar":
        _check_planar_reach(tr)
    if obs is not None:
        if obs["center"] is None:
            raise InvalidParameter(
                "obstacle.center must be set (a list of coordinates [m]) when obstacle.radius is")
        if len(obs["center"]) != dims:
            raise InvalidParameter(f"obstacle.center must have {dims} coordinates for a {kind} task, got "
                                   f"{len(obs['center'])}; valid: (x, z) a cylinder on the planar task, (x, y, z) a sphere")
        if dims == 2 and tree["robot"] != PLANAR_ROBOT:
            raise InvalidParameter("a planar obstacle (x, z) needs the planar PUMA; valid: a sphere (x, y, z) "
                                   "with a 3-D task")
        Obstacle.from_params(obs)  # the shape's own checks (shape, size, quat)
        d = float(np.linalg.norm(obs["center"]))
        if d <= obs["radius"]:
            raise InvalidParameter(
                f"obstacle contains the robot base: its centre is {d:.4f} m from the origin and its radius "
                f"{obs['radius']:g} m; valid: radius < distance from the origin"
            )
    if resolver is None:
        pass_obstacle(tree)
        resolver = make_resolver(tree["resolver"], **tree["resolver_params"])
    check = tree["initial"]["check_limits"]
    if check:
        _check_limits(model, seed, f"start configuration seed initial.q_deg = "
                      f"{seed_deg if seed_deg is not None else np.rad2deg(seed).round(3).tolist()}")
    path = trajectory_of(tree, model.task)
    start = path(0.0).x
    q0, residual, iters = project_seed(model, seed, start)
    if not residual < IK_TOL or not np.all(np.isfinite(q0)):
        raise InvalidParameter(
            f"the start configuration did not converge: from the seed {np.rad2deg(seed).round(3).tolist()} deg "
            f"the tool stays {residual:.3g} m from the start point {start[:dims].round(4).tolist()} after {iters} "
            f"iterations; valid: a seed from which the start point is reached")
    if tree["robot"] != PLANAR_ROBOT:
        _check_path_reach(model, q0, path)
    q_on_path = q0
    q0 = resolver.start_configuration(model, q0)  # e.g. onto the extended Jacobian's g = 0
    if check:
        _check_limits(model, q0, f"projected start configuration {np.rad2deg(q0).round(2).tolist()} deg")
    if obs is not None:
        _check_start_clear(model, q0, obs, loaded)
    resolver.reset(model, q0)  # builds the resolver's criteria: a bad criterion name fails here
    # the seed itself when it is already the start (no degree round trip)
    unchanged = iters == 0 and q0 is q_on_path and seed_deg is not None
    tree["initial"]["q0_deg"] = list(seed_deg) if unchanged else np.rad2deg(q0).tolist()
    tree["sim"]["duration"] = float(duration)
    return tree


@dataclass
class Result:
    """A run: its scenario name, the loop's Record, the resolved parameters, the metrics."""

    scenario: str
    record: object
    params: dict
    metrics: dict


def plant_of(params: dict, loaded=None, task: Task | None = None) -> Plant:
    """The MuJoCo plant of a resolved tree: its robot, obstacle, step and task."""
    obs = params["obstacle"]
    loaded = load_robot(params) if loaded is None else loaded
    task = robot_model(params, loaded).task if task is None else task
    return Plant(None if obs is None else Obstacle.from_params(obs), dt=params["sim"]["dt"],
                 robot=loaded, task=task)


def _orientation_gains(ctl: dict):
    """(kp, kv) of the orientation coordinates where either is set, else None (the
    position's gains on every coordinate)."""
    kp, kv = ctl.get("kp_orientation"), ctl.get("kv_orientation")
    if kp is None and kv is None:
        return None
    return (ctl["kp"] if kp is None else kp, ctl["kv"] if kv is None else kv)


def run_params(params: dict, resolver=None):
    """Simulate a resolved parameter tree (from :func:`resolve_params`); the Record.
    ``resolver`` (a Resolver instance) stands for ``params["resolver"]`` where given."""

    sim, ctl = params["sim"], params["controller"]
    loaded = load_robot(params)
    model = robot_model(params, loaded)
    plant = plant_of(params, loaded, model.task)
    offset = params["payload"].get("offset")
    if offset is not None:  # where the payload will sit, on the model and the plant alike
        model.set_payload(0.0, offset)
        plant.set_payload(0.0, offset)
    if resolver is None:
        resolver = make_resolver(params["resolver"], **params["resolver_params"])
    record = run(model, plant, resolver, trajectory_of(params, model.task), np.deg2rad(params["initial"]["q0_deg"]),
                 kp=ctl["kp"], kv=ctl["kv"], dt=sim["dt"], duration=sim["duration"],
                 orientation_gains=_orientation_gains(ctl),
                 payload=Payload(params["payload"]["mass"], params["payload"]["time"]))
    return record


def run_scenario(name: str, overrides=()) -> Result:
    """Resolve, check and simulate scenario ``name``; the metrics are computed on the plant."""

    params = resolve_params(name, overrides)
    record = run_params(params)
    return Result(name, record, params, compute_metrics(record, params, robot_model(params)))


def simulate(resolver="pinv", trajectory: TrapezoidalCircle | None = None, q0=None, *, robot: str | None = None,
             task: str | None = None, frame: str | None = None, kp: float | None = None,
             kv: float | None = None, dt: float | None = None, duration: float | None = None,
             obstacle: Obstacle | None = None, payload: Payload | None = None, check_limits: bool = True,
             resolver_params: dict | None = None) -> Result:
    """One run from objects, with the scenarios' defaults and checks (:func:`resolve_tree`).

    Args:
        resolver: a :class:`~puma_redundancy.resolvers.Resolver` instance, or a registered
            name built with ``resolver_params``.
        trajectory: the desired circle; default the nominal circle of :data:`DEFAULTS` on
            the planar PUMA, a 10 cm horizontal circle through the tool at the home posture
            on another robot.
        robot: a registered robot name or a robot file (.xml MJCF, .urdf); default the
            planar PUMA.
        task: the task kind (planar, position, pose, position_axis); default planar on the
            planar PUMA, position on another robot. frame: the tool frame, default the
            robot's.
        q0: the seed of the start configuration [rad] (n,), default the nominal seed; the run
            starts at the nearest configuration with the tool on the path's start point (and
            on the resolver's own manifold, e.g. the extended Jacobian's g = 0).
        kp, kv: task PD gains [1/s², 1/s]; default 400 and 40.
        dt: control and plant step [s], default 1e-3; duration [s], default the path's.
        obstacle: a disc obstacle in the plant, default none. An obstacle-aware resolver
            given by name is told of it; an instance keeps its own.
        payload: a point mass at the tool attached at a time, default none.
        check_limits: refuse a start outside the joint ranges.

    Returns the :class:`Result` (``scenario`` "simulate"): record, resolved parameters and
    metrics. Bad input raises InvalidParameter with one line, before anything runs."""
    tree = copy.deepcopy(DEFAULTS)
    if robot is not None:
        _rebase_robot(tree, robot, {"robot"})
        apply_override(tree, "robot", robot)
    given = {"controller.kp": kp, "controller.kv": kv, "sim.dt": dt, "sim.duration": duration,
             "initial.check_limits": check_limits, "task.kind": task, "task.frame": frame}
    if trajectory is not None:
        if not isinstance(trajectory, TrapezoidalCircle):
            raise InvalidParameter(f"trajectory must be a TrapezoidalCircle, got {type(trajectory).__name__}")
        given.update({"trajectory.center": list(trajectory.center), "trajectory.normal":
                      None if trajectory.normal is None else list(trajectory.normal),
                      "trajectory.radius": trajectory.radius,
                      "trajectory.period": trajectory.period, "trajectory.revolutions": trajectory.revolutions,
                      "trajectory.accel_time": trajectory.accel_time,
                      "trajectory.start_angle_deg": math.degrees(trajectory.start_angle),
                      "trajectory.direction": trajectory.direction})
    if q0 is not None:
        given["initial.q_deg"] = np.rad2deg(np.asarray(q0, dtype=float)).tolist()
    if obstacle is not None:
        given["obstacle"] = {"center": list(obstacle.center), "radius": obstacle.radius}
        if not obstacle.planar:
            given["obstacle"].update(shape=obstacle.shape, quat=list(obstacle.quat),
                                     **({"size": list(obstacle.size)} if obstacle.size else {}))
    if payload is not None:
        given.update({"payload.mass": payload.mass, "payload.time": payload.time})
    for key, value in given.items():
        if value is not None:
            apply_override(tree, key, value)
    if isinstance(resolver, str):
        apply_override(tree, "resolver", resolver)
        apply_override(tree, "resolver_params", dict(resolver_params or {}))
        instance = None
    elif isinstance(resolver, Resolver):
        if resolver_params:
            raise InvalidParameter("resolver_params go with a resolver name; an instance carries its own")
        tree["resolver"] = getattr(resolver, "registered_name", type(resolver).__name__)
        instance = resolver
    else:
        raise InvalidParameter(f"resolver must be a Resolver instance or a registered name, got {resolver!r}")
    params = resolve_tree(tree, instance)
    record = run_params(params, instance)
    return Result("simulate", record, params, compute_metrics(record, params, robot_model(params)))
