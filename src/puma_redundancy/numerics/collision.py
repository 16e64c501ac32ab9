r"""Link–obstacle distances of the controller from Pinocchio's collision model (coal), for
any robot and any 3-D obstacle.

**The same shapes as the plant.** :func:`link_geometry` copies the plant's link geoms
(the robot's ``link_geoms``, from its compiled MuJoCo model) into a
``pinocchio.GeometryModel``: spheres, capsules, cylinders and boxes as the coal
primitives of the same sizes, meshes as the convex hull of the mesh's vertices (what
MuJoCo collides: it replaces every mesh by its hull), each fixed to the Pinocchio joint
that moves its body at the pose MuJoCo gives it. The obstacle is the plant's own geom
(:meth:`..robot.plant.Obstacle.geom`). So the controller's distances and the plant's
``mj_geomDistance`` measure one geometry (checked in tests/test_collision.py).

**Distances and gradients.** ``pin.computeDistances`` gives, for each link–obstacle pair,
the signed distance c (negative under penetration: coal's EPA), the witness points p₁ on
the link and p₂ on the obstacle and the unit normal n̂ from the link to the obstacle.
With the obstacle fixed, the envelope theorem gives the gradient from the witness point's
velocity alone (the witnesses' sliding on the surfaces changes c to second order only):

    ∂c/∂q = −n̂ᵀ J_p₁,   J_p₁ = J_v − [p₁ − o]× J_ω,

J_p₁ the Jacobian of the point p₁ fixed to the link's joint frame (origin o; J_v, J_ω
Pinocchio's joint Jacobian in the world-aligned frame). It is exact where the witness is
unique (smooth in q), and a subgradient where two witnesses tie (a face parallel to a
face).

**Second order.** A velocity damper or task priority at the acceleration level needs
c̈ = ∇c·q̈ + κ, κ = q̇ᵀ Hess c q̇. Its part from the witness point's own acceleration,
−n̂ᵀ J̇_p₁ q̇, is not enough: the rotation of n̂ and the sliding of the witnesses over the
surfaces are of the same size (measured on the Panda and arm4 at random states:
errors of 3–30 m/s² on κ of 2–25 m/s²). κ is therefore the central difference of
∇c·q̇ along q̇ (two more distance queries, step :data:`CURVATURE_STEP`), exact to
O(step²) where the witness is unique and smooth (tested against the second difference
of c itself in tests/test_collision.py).
"""

from __future__ import annotations

import coal
import mujoco
import numpy as np
import pinocchio as pin

from ..errors import InvalidParameter
from ..robot.plant import Obstacle
from .distance import Clearances, LinkDistance, nearest_element

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Step [rad] in q of the central difference of ∇c·q̇ along q̇ that gives κ: its error is
#: O(step²) where the witness is unique (measured against the second difference of c:
#: at most 5e-6 m/s² on curvatures of a few m/s², the same at 1e-7 and 1e-5 rad).
CURVATURE_STEP = 1e-6

#: GJK and EPA tolerance [m] of the distance queries, far below any clearance that matters,
#: so that the controller's side is not the limit of its agreement with the plant: on the
#: Panda against a capsule the two differ by 1.9e-7 m at coal's default 1e-6 and by 1.3e-7 m
#: at 1e-10, the rest being MuJoCo's own convex-collision tolerance (``ccd_tolerance`` 1e-6).
GJK_TOLERANCE = 1e-10

_G = mujoco.mjtGeom


def coal_shape(geom_type: int, size, vertices=None) -> coal.CollisionGeometry:
    """The coal primitive of a MuJoCo geom of type ``geom_type`` and MuJoCo's ``size``
    (sphere: radius; capsule, cylinder: radius, half-length; box: half-extents) [m], or
    the convex hull of ``vertices`` (k, 3) [m] for a mesh."""
    s = np.asarray(size, dtype=float)
    if geom_type == _G.mjGEOM_SPHERE:
        return coal.Sphere(s[0])
    if geom_type == _G.mjGEOM_CAPSULE:
        return coal.Capsule(s[0], 2.0 * s[1])
    if geom_type == _G.mjGEOM_CYLINDER:
        return coal.Cylinder(s[0], 2.0 * s[1])
    if geom_type == _G.mjGEOM_BOX:
        return coal.Box(*(2.0 * s[:3]))
    if geom_type == _G.mjGEOM_MESH:
        points = coal.StdVec_Vec3s()
        points.extend(np.asarray(vertices, dtype=float))
        return coal.Convex.convexHull(points, False, "")  # qhull's default options
    raise InvalidParameter(f"collision geom type {mujoco.mjtGeom(geom_type).name} is not supported; valid: "
                           "sphere, capsule, cylinder, box, mesh")


def _moving_joint(mj: mujoco.MjModel, body: int, model: pin.Model) -> int:
    """The Pinocchio joint that moves MuJoCo body ``body``: the first joint met walking up
    from it (0, the universe, for a body fixed to the world)."""
    while body > 0 and mj.body_jntnum[body] == 0:
        body = mj.body_parentid[body]
    if body == 0:
        return 0
    name = mj.joint(mj.body_jntadr[body]).name
    if not model.existJointName(name):
        raise InvalidParameter(f"collision geometry: plant joint {name!r} is not in the controller's model")
    return model.getJointId(name)


def _se3(pos, mat) -> pin.SE3:
    return pin.SE3(np.asarray(mat, dtype=float).reshape(3, 3), np.asarray(pos, dtype=float))


def link_geometry(loaded, model: pin.Model) -> pin.GeometryModel:
    """The plant's link geoms of ``loaded`` (a :class:`..robot.description.LoadedRobot`) as
    a ``pinocchio.GeometryModel`` of ``model`` (module doc): one geometry object per link
    geom, of the geom's name, placed on its joint at the pose of the plant at the robot's
    home posture (the placement is rigid, so any posture gives it)."""
    mj = loaded.plant_spec().compile()
    md = mujoco.MjData(mj)
    md.qpos[:] = loaded.home
    mujoco.mj_kinematics(mj, md)
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(loaded.home, dtype=float))
    geometry = pin.GeometryModel()
    for name in loaded.link_geoms:
        g = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name)
        kind = int(mj.geom_type[g])
        vertices = None
        if kind == _G.mjGEOM_MESH:
            mesh = mj.geom_dataid[g]
            start = mj.mesh_vertadr[mesh]
            vertices = mj.mesh_vert[start:start + mj.mesh_vertnum[mesh]]
        joint = _moving_joint(mj, int(mj.geom_bodyid[g]), model)
        placement = data.oMi[joint].actInv(_se3(md.geom_xpos[g], md.geom_xmat[g]))
        geometry.addGeometryObject(pin.GeometryObject(name, joint, placement,
                                                      coal_shape(kind, mj.geom_size[g], vertices)))
    return geometry


def obstacle_geometry(obstacle: Obstacle) -> pin.GeometryObject:
    """The obstacle as a geometry object fixed to the world (:meth:`Obstacle.geom`)."""
    kind, size, pos, quat = obstacle.geom()
    w, x, y, z = quat
    placement = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.asarray(pos, dtype=float))
    return pin.GeometryObject("obstacle", 0, placement, coal_shape(kind, size))


class CollisionDistance(LinkDistance):
    """The clearance of every plant link geom to a 3-D obstacle, with ∂c/∂q = −n̂ᵀJ_p₁ and
    κ = q̇ᵀ Hess c q̇ (module doc), from coal through ``pin.computeDistances``.

    Args:
        model: the controller's Pinocchio model (``pin.Model``; the joints of ``loaded``).
        loaded: the robot (:class:`..robot.description.LoadedRobot`) whose plant geoms
            are the links.
        obstacle: the :class:`..robot.plant.Obstacle` (3-D).

    Attributes:
        names: the link geoms' names (L,).
    """

    def __init__(self, model: pin.Model, loaded, obstacle: Obstacle):
        if obstacle.planar:
            raise InvalidParameter("collision distances need a 3-D obstacle (x, y, z); valid: the planar arm's "
                                   "capsule distances for a planar obstacle")
        self.model = model
        self.data = model.createData()
        self.geometry = link_geometry(loaded, model)
        self.names = tuple(loaded.link_geoms)
        self.links = len(self.names)
        ob = self.geometry.addGeometryObject(obstacle_geometry(obstacle))
        for k in range(self.links):
            self.geometry.addCollisionPair(pin.CollisionPair(k, ob))
        self.geometry_data = pin.GeometryData(self.geometry)
        for request in self.geometry_data.distanceRequests:
            request.gjk_tolerance = request.epa_tolerance = GJK_TOLERANCE
            request.enable_signed_distance = True
        #: the pairs' distance results, each held once: references into the geometry data's
        #: vector (its size is fixed once the pairs are added), which every query updates in
        #: place; indexing the vector instead builds a new Python object at every read
        self.results = list(self.geometry_data.distanceResults)
        #: the Pinocchio joint that carries each link geom
        self.joints = [int(self.geometry.geometryObjects[k].parentJoint) for k in range(self.links)]
        #: support (L, n): 1 where joint k moves link geom i (k on the chain to its joint)
        self.support = np.array([[1.0 if k + 1 in model.supports[j] else 0.0 for k in range(model.nv)]
                                 for j in self.joints])
        kind, size, _, _ = obstacle.geom()
        #: c + s: from the obstacle's core (a sphere's centre, a capsule's or cylinder's axis,
        #: a box shrunk by its smallest half-extent) to the link surface
        s = min(size[:3]) if kind == _G.mjGEOM_BOX else size[0]
        self.offset = np.full(self.links, float(s))

    def _place(self, q, dq=None) -> None:
        """Forward kinematics (with joint velocities where ``dq`` is given) and the geoms'
        placements at q."""
        if dq is None:
            pin.forwardKinematics(self.model, self.data, q)
        else:
            pin.forwardKinematics(self.model, self.data, q, dq)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)

    def nearest(self, q) -> tuple[int, float]:
        """The link geom nearest the obstacle at q and its clearance [m]: the pair
        ``pin.computeDistances`` returns, the one distance read. Where it returns no link's
        pair (every clearance +inf or NaN) the links' clearances are read and the nearest is
        :func:`..numerics.distance.nearest_element`'s: the first NaN one, else the first link."""
        self._place(np.asarray(q, dtype=float))
        k = pin.computeDistances(self.geometry, self.geometry_data)
        if k >= self.links:
            return nearest_element([self.results[i].min_distance for i in range(self.links)])
        return k, self.results[k].min_distance

    def _slopes(self, q, dq, rows) -> np.ndarray:
        """ċ = −n̂ · (velocity of the link's witness point) for the link geoms ``rows`` at
        (q, q̇), one distance query per row: the point moves with its joint's spatial
        velocity (v, ω) at the world origin, ṗ = v + ω × p."""
        self._place(q, dq)
        gm, gd, data = self.geometry, self.geometry_data, self.data
        out = np.empty(len(rows))
        for i, k in enumerate(rows):
            res = pin.computeDistance(gm, gd, k)
            j = self.joints[k]
            motion = data.oMi[j].act(data.v[j])
            out[i] = -float(res.normal @ (motion.linear + pin.skew(motion.angular) @ res.getNearestPoint1()))
        return out

    def __call__(self, q, dq=None, order: int = 1, rates_for=None) -> Clearances:
        """Clearances (L,) [m]; at order 1 ∂c/∂q and, where q̇ is given, κ = q̇ᵀ Hess c q̇ by
        the central difference of ċ = ∇c·q̇ along q̇ (step :data:`CURVATURE_STEP` [rad] in
        q). ``rates_for``: a function of the clearances (a list of L floats) giving the
        indices (a list) of the links whose ∂c/∂q and κ are wanted, the others' rows left
        NaN (the distance queries of κ are per link: a resolver that uses the links near
        the obstacle only asks for them); default every link."""
        q = np.asarray(q, dtype=float)
        self._place(q)
        pin.computeDistances(self.geometry, self.geometry_data)
        results = self.results
        values = [r.min_distance for r in results]
        value = np.array(values)
        if order < 1:
            return Clearances(value, None, None, self.offset)
        rows = list(range(self.links)) if rates_for is None else rates_for(values)
        gradient = np.empty((self.links, self.model.nv))
        gradient.fill(np.nan)
        if rows:
            J = pin.computeJointJacobians(self.model, self.data, q)
            for k in rows:
                n_hat, p1 = results[k].normal, results[k].getNearestPoint1()
                gradient[k] = -(n_hat @ J[:3] + (pin.skew(p1) @ n_hat) @ J[3:]) * self.support[k]
        curvature = None
        if dq is not None:
            dq = np.asarray(dq, dtype=float)
            curvature = np.empty(self.links)
            curvature.fill(np.nan)
            if rows:
                curvature[rows] = 0.0
                speed = float(np.linalg.norm(dq))
                if speed > 0:
                    step = (CURVATURE_STEP / speed) * dq
                    curvature[rows] = ((self._slopes(q + step, dq, rows) - self._slopes(q - step, dq, rows))
                                       * (speed / (2.0 * CURVATURE_STEP)))
        return Clearances(value, gradient, curvature, self.offset, rows)
