"""SeaRobot: the one owner of the link side's Pinocchio model and data.

It loads the URDF named by a :class:`~sea_multilink.config.RobotConfig`, checks it (names,
joint types, masses, inertias), locks the joints the config locks (Pinocchio's reduced
model), adds an operational frame per accelerometer and per contact point, and exposes what
the other modules need: M, C, g and RNEA/ABA through Pinocchio, sensor frame kinematics, and
the SEA parameters as arrays in joint order (Pinocchio's velocity order, ``joint_names``).

Continuous URDF joints are loaded as unbounded revolute joints, so every SEA joint has one
configuration coordinate q [rad] (Pinocchio would otherwise use a (cos q, sin q) pair).

The convenience methods (``mass_matrix``, ``frame_placement``, ...) run on ``self.data`` and
return copies; each says which Pinocchio algorithm it calls. A consumer that runs Pinocchio
passes itself in a loop (the simulator, the estimator's observers, a controller, a viewer)
owns its Data (:meth:`SeaRobot.new_data`), so no result held in one Data is overwritten by
another consumer's pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from sea_multilink.config import (
    AccelerometerConfig,
    ContactConfig,
    RobotConfig,
    load_config,
)
from sea_multilink.errors import ConfigError, IdentificationError, InputError, ModelError
from sea_multilink.robot.calibration import CalibrationInfo, apply_calibration
from sea_multilink.robot.frames import frame_jacobian, joint_axis, mount_placement
from sea_multilink.robot.urdf import (
    MOVABLE_JOINT_TYPES,
    UrdfJoint,
    build_models,
    check_rotational_inertia,
    check_urdf_inertials,
    parse_urdf,
    resolve_urdf,
)

FloatArray = NDArray[np.float64]


def workspace_poses(lower: FloatArray, upper: FloatArray, n: int = 64) -> list[FloatArray]:
    """``n`` seeded random poses [rad] inside the limits (each clipped to ±π): the sample of
    the workspace that ``init``'s placeholders, ``check``'s plausibility warnings and the
    link glitch rule's inertia bound (inputs/gating.py) use."""
    rng = np.random.default_rng(0)
    lo = np.maximum(lower, -math.pi)
    hi = np.minimum(upper, math.pi)
    return [lo + (hi - lo) * rng.random(len(lo)) for _ in range(n)]


class SeaRobot:
    """A robot whose joints are series elastic actuators, on Pinocchio.

    Attributes:
        config: the validated robot config.
        urdf_path: the URDF file.
        model, data: the reduced Pinocchio model (locked joints removed) and its data.
        joint_names: SEA joints in velocity order; every per-joint array follows it.
        sensor_names, sensor_frame_ids: accelerometers and their operational frames.
        sensor_joint_index: index in ``joint_names`` of the joint whose filter uses each sensor.
        contact_names, contact_frame_ids: contact points and their operational frames.
        K, J_m, f_v, f_c, C_link, gear_ratio, torque_limit: SEA parameters [SI], shape (n,).
        link_encoder_step, motor_encoder_step: encoder quantum at the link side [rad], (n,).
    """

    def __init__(self, config: RobotConfig):
        self.config = config
        #: What :meth:`calibrated` applied (None: the nominal robot of the YAML).
        self.calibration: CalibrationInfo | None = None
        self.urdf_path = resolve_urdf(config)
        tree, urdf_joints, urdf_links = parse_urdf(self.urdf_path, config)
        self._check_names(urdf_joints, urdf_links)
        check_urdf_inertials(tree, self.urdf_path)
        full, self.model, lock_ids, q_ref = build_models(
            tree, config.locked_joints, self.urdf_path, gravity=config.gravity
        )
        self._full_model, self._lock_ids, self._q_locked = full, lock_ids, q_ref
        self._check_masses()
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        self.n = self.model.nv
        joints = [config.joint(name) for name in self.joint_names]
        self.K = np.array([j.stiffness for j in joints])
        self.J_m = np.array([j.motor_inertia for j in joints])
        self.f_v = np.array([j.motor_viscous for j in joints])
        self.f_c = np.array([j.motor_coulomb for j in joints])
        self.C_link = np.array([j.link_viscous for j in joints])
        self.gear_ratio = np.array([j.gear_ratio for j in joints])
        self.torque_limit = np.array([j.torque_limit for j in joints])
        self.motor_torque_noise = np.array([j.motor_torque_noise for j in joints])
        self.link_encoder_step = np.array([2 * math.pi / 2**j.link_encoder_bits for j in joints])
        self.motor_encoder_step = np.array(
            [2 * math.pi / 2**j.motor_encoder_bits / j.gear_ratio for j in joints]
        )
        self.sensor_names = tuple(a.name for a in config.accelerometers)
        self.sensor_frame_ids, self.sensor_joint_index = self._add_sensor_frames()
        self.contact_names = tuple(c.name for c in config.contacts)
        self.contact_frame_ids = self._add_contact_frames()
        self.data: pin.Data = self.model.createData()
        self.q_lower = self.model.lowerPositionLimit.copy()
        self.q_upper = self.model.upperPositionLimit.copy()
        self._check_home()

    @classmethod
    def from_yaml(cls, path_or_name: str | Path, *, calibrated: bool = True) -> SeaRobot:
        """Load a robot from its YAML file, or a bundled robot by name (``paper_rig``, ...).

        Args:
            calibrated: apply the config's ``calibration:`` results (identified SEA values,
                link inertias, accelerometer mounts and biases): the robot as the software
                believes it is, for estimators, controllers and viewers. False: the nominal
                robot of the YAML alone (a simulation's plant, a prior for identification).
                ``robot.calibration`` says what was applied and from which files.
        """
        config = load_config(path_or_name)
        return cls.calibrated(config) if calibrated else cls(config)

    @classmethod
    def calibrated(cls, config: RobotConfig) -> SeaRobot:
        """The robot of ``config`` with its ``calibration:`` results applied (the nominal robot
        when the config has none; see :func:`sea_multilink.robot.calibration.apply_calibration`).

        Raises:
            IdentificationError: a result file that cannot be read, or identified link
                inertias that do not fit the robot or are not physically consistent.
        """
        applied, pi, info = apply_calibration(config)
        robot = cls(applied)
        if pi is not None:
            robot._set_link_parameters(pi, info.files[0] if info else None)
        robot.calibration = info
        return robot

    def with_joint_values(self, **fields: ArrayLike) -> SeaRobot:
        """A robot built from this one's config with per-joint SEA values replaced: each
        keyword a joint field of the config (``stiffness``, ``motor_inertia``,
        ``motor_coulomb``, ``link_viscous``, ...), its value one number per joint in joint
        order (n,) [SI]. Built as ``SeaRobot(config)``: a calibration applied to this robot is
        not carried over. For model errors and variants in studies and tests."""
        cfg = self.config
        known = type(cfg.joints[0]).model_fields if cfg.joints else {}
        values = {}
        for name, v in fields.items():
            if name not in known:
                raise InputError(f"'{name}' is not a joint field; joint fields are {sorted(known)}")
            values[name] = self.joint_vector(v, name)
        joints = [
            jc.model_copy(update={k: float(v[i]) for k, v in values.items()})
            for i, jc in enumerate(cfg.joints)
        ]
        return SeaRobot(cfg.model_copy(update={"joints": joints}))

    def with_scaled_links(self, factor: float) -> SeaRobot:
        """This robot rebuilt with every body's inertial parameters π (mass, first and second
        moments: Pinocchio's ``toDynamicParameters``) times ``factor``, centres of mass kept:
        a model error of known size (a robot believed ``factor - 1`` too heavy), for
        studies of the estimators' and controllers' robustness."""
        if not factor > 0:
            raise InputError(f"link inertia factor {factor} is not allowed: give a number > 0")
        pi = np.concatenate(
            [self.model.inertias[b + 1].toDynamicParameters() for b in range(self.n)]
        )
        robot = SeaRobot(self.config)
        robot._set_link_parameters(factor * pi, None)
        robot.calibration = self.calibration
        return robot

    def _set_link_parameters(self, pi: FloatArray, source: Path | None) -> None:
        """Write π (10 per body, Pinocchio's order) into the model's inertias, after checking
        that every body is physically consistent (mass > 0, inertia about the COM positive
        definite with the triangle inequality: the pseudo-inertia positive definite)."""
        if pi.shape[0] < 10 * self.n:
            raise IdentificationError(
                f"{source}: link parameters have {pi.shape[0]} entries; robot "
                f"'{self.config.name}' needs {10 * self.n} (10 per body)"
            )
        inertias = [
            pin.Inertia.FromDynamicParameters(pi[10 * b : 10 * b + 10]) for b in range(self.n)
        ]
        for b, inertia in enumerate(inertias):
            if not inertia.mass > 0:
                raise IdentificationError(
                    f"{source}: identified mass of body {b + 1} is {inertia.mass} kg; not applied"
                )
            try:
                check_rotational_inertia(
                    np.array(inertia.inertia), f"identified body {b + 1}", source
                )
            except ModelError as e:
                raise IdentificationError(f"{e}; the identified inertias are not applied") from None
        for b, inertia in enumerate(inertias):
            self.model.inertias[b + 1] = inertia

    # ----------------------------------------------------------------- validation
    def _check_names(self, urdf_joints: dict[str, UrdfJoint], urdf_links: list[str]) -> None:
        cfg, path = self.config, self.config.path
        movable = sorted(n for n, j in urdf_joints.items() if j.type in MOVABLE_JOINT_TYPES)
        for i, j in enumerate(cfg.joints):
            key = f"joints[{i}].name"
            if j.name not in urdf_joints:
                raise ConfigError(
                    f"joint '{j.name}' is not in the URDF {self.urdf_path.name}; its movable "
                    f"joints are {movable}",
                    file=path,
                    key=key,
                )
            jtype = urdf_joints[j.name].type
            if jtype == "fixed":
                raise ConfigError(
                    f"joint '{j.name}' is fixed in the URDF: it does not move, so it is neither "
                    f"an SEA joint nor a locked one; remove it from 'joints' (movable joints: "
                    f"{movable})",
                    file=path,
                    key=key,
                )
            if jtype not in ("revolute", "continuous"):
                raise ConfigError(
                    f"joint '{j.name}' is {jtype} in the URDF; an SEA joint must be revolute or "
                    "continuous (lock it under locked_joints instead)",
                    file=path,
                    key=key,
                )
        sea_set = {j.name for j in cfg.joints}
        for i, j in enumerate(cfg.joints):
            leader = urdf_joints[j.name].mimic
            if leader is not None:
                raise ConfigError(
                    f"joint '{j.name}' mimics '{leader}' in the URDF (<mimic>): it is not "
                    "actuated on its own, so it cannot be an SEA joint; sea_multilink does not "
                    "model mimic couplings: lock it under locked_joints (with its leader, if "
                    "that is not an SEA joint)",
                    file=path,
                    key=f"joints[{i}].name",
                )
        for name in cfg.locked_joints:
            leader = urdf_joints[name].mimic if name in urdf_joints else None
            if leader in sea_set:
                raise ConfigError(
                    f"locked joint '{name}' mimics the SEA joint '{leader}' in the URDF "
                    "(<mimic>): held still it would not follow it, and sea_multilink does not "
                    "model mimic couplings; remove the <mimic> from the URDF (the joint then "
                    "stays locked) or give it its own actuator",
                    file=path,
                    key=f"locked_joints.{name}",
                )
            if name not in urdf_joints or urdf_joints[name].type not in MOVABLE_JOINT_TYPES:
                raise ConfigError(
                    f"locked joint '{name}' is not a movable joint of the URDF; movable joints "
                    f"are {movable}",
                    file=path,
                    key=f"locked_joints.{name}",
                )
            if urdf_joints[name].type in ("floating", "planar"):
                raise ConfigError(
                    f"locked joint '{name}' is {urdf_joints[name].type}; only 1-DOF joints can "
                    "be locked",
                    file=path,
                    key=f"locked_joints.{name}",
                )
        listed = {j.name for j in cfg.joints} | set(cfg.locked_joints)
        unlisted = [n for n in movable if n not in listed]
        if unlisted:
            raise ConfigError(
                f"movable URDF joints {unlisted} are neither SEA joints nor locked; list each "
                "under 'joints' or under 'locked_joints: {name: value}'",
                file=path,
                key="joints",
            )
        placed: tuple[tuple[str, Sequence[AccelerometerConfig | ContactConfig]], ...] = (
            ("accelerometers", cfg.accelerometers),
            ("contacts", cfg.contacts),
        )
        for key, items in placed:
            for i, item in enumerate(items):
                if item.link not in urdf_links:
                    raise ConfigError(
                        f"link '{item.link}' is not in the URDF; its links are "
                        f"{sorted(urdf_links)}",
                        file=path,
                        key=f"{key}[{i}].link",
                    )
        sea = [j.name for j in cfg.joints]
        for i, a in enumerate(cfg.accelerometers):
            if a.joint not in sea:
                raise ConfigError(
                    f"joint '{a.joint}' is not an SEA joint; SEA joints are {sea}",
                    file=path,
                    key=f"accelerometers[{i}].joint",
                )

    def _check_home(self) -> None:
        """A ``home`` outside the URDF's joint limits is refused (never clipped in silence)."""
        if self.config.home is None:
            return
        for k, (j, value) in enumerate(zip(self.config.joints, self.config.home, strict=True)):
            i = self.joint_names.index(j.name)
            lo, hi = self.q_lower[i], self.q_upper[i]
            if not lo <= value <= hi:
                degrees = (
                    f" ({value:g} looks like degrees: {math.radians(value):.4g} rad)"
                    if abs(value) > 2 * math.pi
                    else ""
                )
                raise ConfigError(
                    f"home[{k}] = {value} rad for joint '{j.name}' is outside its URDF limits "
                    f"[{lo:g}, {hi:g}] rad{degrees}; give a pose inside them, in radians",
                    file=self.config.path,
                    key=f"home[{k}]",
                )

    def _body_name(self, joint_id: int) -> str:
        for f in self.model.frames:
            if f.parentJoint == joint_id and f.type == pin.FrameType.BODY:
                return str(f.name)
        return str(self.model.names[joint_id])

    def _check_masses(self) -> None:
        for jid in range(1, self.model.njoints):
            inertia = self.model.inertias[jid]
            what = f"link '{self._body_name(jid)}' (moved by joint '{self.model.names[jid]}')"
            if not inertia.mass > 0:
                raise ModelError(
                    f"{what} has mass {inertia.mass} kg; every moving link needs mass > 0",
                    file=self.urdf_path,
                )
            check_rotational_inertia(np.array(inertia.inertia), what, self.urdf_path, thin_rod=True)
        # a thin rod spun about its own axis by its joint alone has no inertia there: M singular
        M = pin.crba(self.model, self.model.createData(), pin.neutral(self.model))
        for j in np.nonzero(np.diag(M) <= 1e-12 * max(float(np.max(np.diag(M))), 1e-300))[0]:
            raise ModelError(
                f"joint '{self.model.names[int(j) + 1]}' moves no inertia about its axis (M_jj = "
                f"{M[j, j]:.3g} kg·m²: a thin rod or point mass on the axis): the joint-space "
                "inertia is singular; give the link its rotational inertia",
                file=self.urdf_path,
            )

    def _ancestors(self, joint_id: int) -> list[int]:
        chain = []
        while joint_id > 0:
            chain.append(joint_id)
            joint_id = self.model.parents[joint_id]
        return chain

    def link_frame_id(self, link: str) -> int:
        """Id of the URDF link ``link``'s frame (a BODY frame: a fixed joint may carry the same
        name, as the Z1's ``gripperStator`` does, and a lookup by name alone then refuses)."""
        return int(self.model.getFrameId(link, pin.FrameType.BODY))

    def _link_frame(self, link: str) -> pin.Frame:
        """A copy of link's frame: the binding's element points into ``model.frames``, which
        ``addFrame`` reallocates (a held reference then reads freed memory)."""
        return pin.Frame(self.model.frames[self.link_frame_id(link)])

    def _add_sensor_frames(self) -> tuple[tuple[int, ...], tuple[int, ...]]:
        frame_ids, joint_index = [], []
        size = self._size()
        for i, a in enumerate(self.config.accelerometers):
            link = self._link_frame(a.link)
            chain = self._ancestors(link.parentJoint)
            if not chain:
                raise ConfigError(
                    f"accelerometer '{a.name}' is on link '{a.link}', which no SEA joint moves "
                    "(it is fixed to the base or behind locked joints only)",
                    file=self.config.path,
                    key=f"accelerometers[{i}].link",
                )
            jid = self.model.getJointId(a.joint)
            if jid not in chain:
                movers = [self.model.names[k] for k in chain]
                raise ConfigError(
                    f"joint '{a.joint}' does not move link '{a.link}'; the joints that do are "
                    f"{movers}",
                    file=self.config.path,
                    key=f"accelerometers[{i}].joint",
                )
            axis_link = self._axis_in_link(link)
            placement = link.placement * mount_placement(a.mount, axis_link)
            self._check_sensor_distance(i, placement, size)
            fid = self.model.addFrame(
                pin.Frame(f"acc:{a.name}", link.parentJoint, placement, pin.FrameType.OP_FRAME)
            )
            frame_ids.append(fid)
            joint_index.append(self.joint_names.index(a.joint))
        return tuple(frame_ids), tuple(joint_index)

    def _size(self) -> float:
        """The robot's size [m]: the longest chain of joint origins from the base, plus the
        largest COM offset of any body."""
        model = self.model
        chain = [0.0] * model.njoints
        for j in range(1, model.njoints):
            chain[j] = chain[model.parents[j]] + float(
                np.linalg.norm(model.jointPlacements[j].translation)
            )
        return max(chain) + max(float(np.linalg.norm(b.lever)) for b in model.inertias)

    def _check_sensor_distance(self, i: int, placement: pin.SE3, size: float) -> None:
        """A mount [m] that puts the sensor further from its joint than twice the robot's
        ``size`` [m] (plus 0.5 m, :meth:`_size`) is a unit mistake (a mount written in cm, an
        angle in degrees turned into a length), not a robot: refused."""
        r = float(np.linalg.norm(placement.translation))
        limit = 2.0 * size + 0.5
        if r > limit:
            a = self.config.accelerometers[i]
            raise ConfigError(
                f"accelerometer '{a.name}': its mount puts it {r:.3g} m from the origin of its "
                f"joint's frame, on a robot {size:.3g} m in size (allowed: at most {limit:.3g} "
                "m); lengths are in metres and angles in radians (a mount written in cm or "
                "degrees?)",
                file=self.config.path,
                key=f"accelerometers[{i}].mount",
            )

    def _axis_in_link(self, link: pin.Frame) -> FloatArray:
        """Axis of the joint carrying ``link``, in the link frame."""
        return link.placement.rotation.T @ joint_axis(self.model, link.parentJoint)

    def axis_in_link(self, link: str) -> FloatArray:
        """Unit axis (3,) of the joint that carries URDF link ``link``, in that link's frame."""
        return self._axis_in_link(self._link_frame(link))

    def joint_axis(self, j: int) -> FloatArray:
        """Unit axis of SEA joint ``j`` (index in ``joint_names``) in its joint frame (the same
        in the parent's placement frame and in the child frame: the joint rotates about it)."""
        return joint_axis(self.model, j + 1)

    def new_data(self) -> pin.Data:
        """A Pinocchio Data of its own for a consumer that runs passes in a loop."""
        return self.model.createData()

    def _add_contact_frames(self) -> tuple[int, ...]:
        ids = []
        for i, c in enumerate(self.config.contacts):
            link = self._link_frame(c.link)
            if link.parentJoint == 0:
                raise ConfigError(
                    f"contact '{c.name}' is on link '{c.link}', which no SEA joint moves",
                    file=self.config.path,
                    key=f"contacts[{i}].link",
                )
            placement = link.placement * pin.SE3(np.eye(3), np.array(c.point, dtype=float))
            ids.append(
                self.model.addFrame(
                    pin.Frame(
                        f"contact:{c.name}", link.parentJoint, placement, pin.FrameType.OP_FRAME
                    )
                )
            )
        return tuple(ids)

    # ----------------------------------------------------------------- inputs
    def joint_vector(self, x: ArrayLike, name: str) -> FloatArray:
        """``x`` as a finite float array (n,) in joint order; InputError naming ``name``."""
        a = np.asarray(x, dtype=float)
        if a.shape != (self.n,):
            raise InputError(
                f"{name} must have shape ({self.n},) in joint order {list(self.joint_names)}, "
                f"got shape {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} has non-finite entries: {a.tolist()}")
        return a

    # ----------------------------------------------------------------- dynamics
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) [kg·m²], (n, n), symmetric (Pinocchio ``crba``)."""
        M = pin.crba(self.model, self.data, self.joint_vector(q, "q"))
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """C(q, q̇) with Ṁ - 2C skew-symmetric [N·m·s/rad] (``computeCoriolisMatrix``)."""
        return pin.computeCoriolisMatrix(
            self.model, self.data, self.joint_vector(q, "q"), self.joint_vector(dq, "dq")
        ).copy()

    def gravity_torque(self, q: ArrayLike) -> FloatArray:
        """g(q) [N·m] (``computeGeneralizedGravity``)."""
        return pin.computeGeneralizedGravity(
            self.model, self.data, self.joint_vector(q, "q")
        ).copy()

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> FloatArray:
        """M q̈ + C q̇ + g [N·m] (``rnea``); the link viscous term C_link q̇ is not included."""
        return pin.rnea(
            self.model,
            self.data,
            self.joint_vector(q, "q"),
            self.joint_vector(dq, "dq"),
            self.joint_vector(ddq, "ddq"),
        ).copy()

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> FloatArray:
        """q̈ [rad/s²] from M q̈ + C q̇ + g = tau (``aba``)."""
        return pin.aba(
            self.model,
            self.data,
            self.joint_vector(q, "q"),
            self.joint_vector(dq, "dq"),
            self.joint_vector(tau, "tau"),
        ).copy()

    def energy(self, q: ArrayLike, dq: ArrayLike, theta: ArrayLike, dtheta: ArrayLike) -> float:
        """Total energy [J]: link kinetic + gravity potential + spring + motor kinetic.

        The gravity potential is Pinocchio's (zero at the world origin)."""
        q, dq = self.joint_vector(q, "q"), self.joint_vector(dq, "dq")
        theta, dtheta = self.joint_vector(theta, "theta"), self.joint_vector(dtheta, "dtheta")
        link_kin = pin.computeKineticEnergy(self.model, self.data, q, dq)
        grav = pin.computePotentialEnergy(self.model, self.data, q)
        spring = 0.5 * float(np.sum(self.K * (theta - q) ** 2))
        motor = 0.5 * float(np.sum(self.J_m * dtheta**2))
        return float(link_kin + grav + spring + motor)

    # ----------------------------------------------------------------- kinematics
    def frame_placement(self, q: ArrayLike, frame: str | int) -> pin.SE3:
        """World placement of a frame (``framesForwardKinematics``); name or frame id."""
        fid = frame if isinstance(frame, int) else self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self.data, self.joint_vector(q, "q"))
        return pin.SE3(self.data.oMf[fid])

    def sensor_placement(self, q: ArrayLike, sensor: str) -> pin.SE3:
        """World placement of an accelerometer's frame."""
        return self.frame_placement(q, self.sensor_frame_ids[self.sensor_names.index(sensor)])

    def frame_jacobian(
        self, q: ArrayLike, frame: int, ref: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED
    ) -> FloatArray:
        """6 x n Jacobian of frame id ``frame`` at q, linear rows first (default
        LOCAL_WORLD_ALIGNED: the frame's origin, world axes). ``computeFrameJacobian``."""
        q = self.joint_vector(q, "q")
        return frame_jacobian(self.model, self.data, q, frame, ref).copy()

    def contact_jacobian(self, q: ArrayLike, contact: int) -> FloatArray:
        """Linear Jacobian (3, n) of a contact point, LOCAL_WORLD_ALIGNED (world axes)."""
        return self.frame_jacobian(q, self.contact_frame_ids[contact])[:3]

    def geometry_model(
        self,
        kind: pin.GeometryType = pin.GeometryType.VISUAL,
        package_dirs: list[str] | None = None,
        urdf_text: str | None = None,
    ) -> pin.GeometryModel:
        """The URDF's visual (or collision) geometry, attached to ``self.model``'s joints.

        Built against the full model and reduced with it when the config locks joints
        (``buildReducedModel``'s geometry overload), so locked links stay where their lock
        puts them. ``package_dirs``: where ``package://`` URIs are looked up. ``urdf_text``:
        the geometry from this URDF text instead of the file (same links; the viewer passes
        the file with its mesh paths resolved, see ``viz/urdf_meshes.py``).

        Raises:
            ConfigError: a mesh cannot be found or read (Pinocchio's message).
        """
        try:
            if urdf_text is None:
                geom = pin.buildGeomFromUrdf(
                    self._full_model, str(self.urdf_path), kind, package_dirs=package_dirs or []
                )
            else:
                geom = pin.buildGeomFromUrdfString(
                    self._full_model, urdf_text, kind, package_dirs=package_dirs or []
                )
        except (ValueError, RuntimeError) as e:
            raise ConfigError(
                f"cannot load the geometry: {e} (package:// URIs are looked up in "
                f"{(package_dirs or [])[:3]} and ROS_PACKAGE_PATH)",
                file=self.urdf_path,
            ) from None
        if self._lock_ids:
            _, geoms = pin.buildReducedModel(
                self._full_model, [geom], self._lock_ids, self._q_locked
            )
            geom = geoms[0]
        return geom

    def neutral(self) -> FloatArray:
        """q = 0 for every SEA joint."""
        return np.zeros(self.n)

    def __repr__(self) -> str:
        return (
            f"SeaRobot('{self.config.name}', joints={list(self.joint_names)}, "
            f"sensors={list(self.sensor_names)}, contacts={list(self.contact_names)})"
        )
