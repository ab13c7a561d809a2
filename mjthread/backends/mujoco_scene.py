"""The MuJoCo scene of the thread: its options, the compiled model, and where things live in it.

`MujocoConfig` holds every option of the physics backend with its default. `Scene` loads
`assets/thread.xml` with dm_control's PyMJCF, writes the options into it, compiles it, and
records the addresses the backend needs (vertex joints, the weld, the camera), so that the
hot path indexes flat arrays instead of looking names up.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import os
from pathlib import Path

import mujoco
import numpy as np

from mjthread import validate
from mjthread.geometry import FIELD_HALF, cell_size

SCENE = ("mjthread.assets", "thread.xml")
"""The scene as package data (the project's assets/ folder, installed as `mjthread.assets`);
`MJTHREAD_SCENE` in the environment names another file instead."""
OBSERVATIONS = ("render", "raster")
"""Values of `MujocoConfig.observation`."""
RIM_HEIGHT = 0.3
"""Height of the table's rim in assets/thread.xml; the gripper must lift below it."""
CAMERA_VIEWS = ("beads", "thread")
"""Values of `MujocoConfig.camera` (see `mjthread.backends.mujoco_camera`)."""


MAX_RENDER_SCALE = 64
"""The most camera pixels per raster cell (64: a 3072 px square render of 48 cells)."""

@dataclasses.dataclass(frozen=True)
class MujocoConfig:
    """Options of the MuJoCo thread: the physics, the pick-and-place program, the guard, the camera."""

    n_nodes: int = 32
    """Vertices of the cable (as the kinematic backend's nodes, so states are interchangeable)."""
    spacing: float = cell_size(48)
    """Rest length of each edge, field units (one 48x48 grid cell)."""
    radius: float = 0.01
    """Radius of the cable (collision and rendering), field units; below spacing / 2."""
    mass: float = 0.05
    """Total mass of the cable, kg (spread evenly over the vertices)."""
    young: float = 0.0
    """Young's modulus of the rod (bending and twist stiffness), Pa; 0: a limp thread, no bending."""
    poisson: float = 0.3
    """Poisson's ratio of the rod (sets the twist stiffness relative to bending)."""
    damping: float = 0.05
    """Rayleigh damping of the rod's elasticity, s (only with young > 0)."""
    drag: float = 0.005
    """Air drag on each vertex, N s per field unit (damping of its slide joints)."""
    friction: float = 0.5
    """Sliding friction coefficient between the cable and the table."""
    rolling_friction: float = 0.01
    """Rolling friction of the cable on the table, field units (stops an elastic rod rolling on)."""
    timestep: float = 0.005
    """Physics time step, s."""
    contact_timeconst: float = 0.01
    """Time constant of the cable's contacts with the table, s (at least 2 time steps)."""
    edge_timeconst: float = 0.002
    """Time constant of the inextensibility constraint on the edges, s (smaller: stiffer)."""
    weld_timeconst: float = 0.01
    """Time constant of the gripper's weld, s."""
    lift: float = 0.05
    """Height the gripper lifts the grasped vertex before moving, field units."""
    glide: float = 0.2
    """Horizontal distance over which the gripper comes down onto the target, field units (0: straight down)."""
    speed: float = 1.0
    """Speed of the gripper while lifting, moving and lowering, field units per second."""
    hold: float = 0.2
    """Time the gripper holds the vertex at the target on the table before releasing, s."""
    rest_speed: float = 5e-3
    """The thread is at rest when no vertex moves faster than this, field units per second."""
    settle: float = 2.0
    """Longest time the thread may take to come to rest after release, s (then it is taken as it is)."""
    check_every: int = 20
    """Steps between rest and divergence checks (one batched rollout call each)."""
    stretch_limit: float = 1.5
    """An edge longer than this many spacings marks the manipulation as diverged."""
    threads: int = 0
    """Threads stepping the simulations (0: one per CPU). Results do not depend on it."""
    observation: str = "render"
    """What `observe` returns: "render" (the top camera's mask of the thread) or "raster"."""
    camera: str = "beads"
    """What the camera mask shows: "beads" (the cable's vertices) or "thread" (the continuous cable)."""
    render_scale: int = 8
    """The camera mask is rendered at this many pixels per grid cell, then any-pooled."""
    shape_angle: float = 30.0
    """Turning-angle limit of the random initial shapes, degrees (the kinematic backend's max_angle)."""

    @property
    def longest_manipulation(self) -> float:
        """Seconds of simulated time the longest manipulation may take: up, across the field's diagonal and
        down at `speed`, held, then settling for at most `settle`."""
        return (2 * self.lift + 2 * np.sqrt(2) * FIELD_HALF + self.glide) / self.speed + self.hold + self.settle

    def __post_init__(self):
        def positive(name, value):
            if validate.number(value, name) <= 0:
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")

        def integer(name, value, minimum):
            object.__setattr__(self, name, validate.integer(value, name, minimum, validate.MAX_BATCH))

        integer("n_nodes", self.n_nodes, 3)
        for name in ("spacing", "radius", "mass", "timestep", "contact_timeconst", "edge_timeconst", "weld_timeconst",
                     "lift", "speed", "rest_speed", "settle"):
            positive(name, getattr(self, name))
        for name in ("young", "damping", "drag", "friction", "rolling_friction", "hold", "glide"):
            validate.number(getattr(self, name), name, 0.0)
        validate.number(self.poisson, "poisson", 0.0, 0.5, open_high=True)
        if self.radius >= self.spacing / 2:
            raise ValueError(f"radius must be below spacing / 2 = {self.spacing / 2:g}, got {self.radius!r}")
        if (self.n_nodes - 1) * self.spacing >= 2.0 * FIELD_HALF:
            raise ValueError(f"n_nodes {self.n_nodes} at spacing {self.spacing:g} make a thread longer than the field is wide")
        if self.lift >= RIM_HEIGHT:
            raise ValueError(f"lift must stay below the table's rim ({RIM_HEIGHT}), got {self.lift!r}")
        integer("check_every", self.check_every, 1)
        if validate.number(self.stretch_limit, "stretch_limit") <= 1.0:
            raise ValueError(f"stretch_limit must be a number > 1, got {self.stretch_limit!r}")
        integer("threads", self.threads, 0)
        validate.choice(self.observation, "observation", OBSERVATIONS)
        validate.choice(self.camera, "camera", CAMERA_VIEWS)
        object.__setattr__(self, "render_scale", validate.integer(self.render_scale, "render_scale", 1, MAX_RENDER_SCALE))
        steps = self.longest_manipulation / self.timestep
        if steps > validate.MAX_STEPS:
            raise ValueError(f"timestep {self.timestep:g}, speed {self.speed:g}, hold {self.hold:g} and settle {self.settle:g}: "
                             f"one manipulation could take {steps:,.0f} physics steps, more than {validate.MAX_STEPS:,}")
        if not 0.0 < validate.number(self.shape_angle, "shape_angle") < 180.0:
            raise ValueError(f"shape_angle must be in (0, 180) degrees, got {self.shape_angle!r}")

    def steps(self, seconds) -> np.ndarray:
        """Whole physics steps covering a duration: seconds (...,) -> (...,) int64 >= 1."""
        return np.maximum(1, np.ceil(np.asarray(seconds) / self.timestep - 1e-9)).astype(np.int64)


class Scene:
    """The compiled model of a `MujocoConfig`, and the addresses the backend uses.

    Attributes (n = config.n_nodes):
      model: the MjModel.
      vertex_body: (n,) body id of each vertex.
      vertex_qpos: (n, 3) qpos address of each vertex's x, y, z slide joint.
      vertex_dof: (n, 3) dof address of the same joints.
      vertex_origin: (n, 3) position of each vertex at qpos = 0.
      weld: equality id of the gripper's weld; the other equalities stay active.
      rest_height: height of a vertex resting on the table.
    """

    def __init__(self, config: MujocoConfig):
        self.config = config
        self.xml = build_xml(config)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        model = self.model
        flex = 0
        start, count = model.flex_vertadr[flex], model.flex_vertnum[flex]
        self.vertex_body = model.flex_vertbodyid[start:start + count].copy()
        joints = model.body_jntadr[self.vertex_body][:, None] + np.arange(3)
        if not (model.body_jntnum[self.vertex_body] == 3).all() or not (model.jnt_type[joints] == mujoco.mjtJoint.mjJNT_SLIDE).all():
            raise RuntimeError("the scene's flex vertices must each have three slide joints")
        self.vertex_qpos = model.jnt_qposadr[joints]
        self.vertex_dof = model.jnt_dofadr[joints]
        self.vertex_origin = model.body_pos[self.vertex_body].copy()
        model.dof_damping[self.vertex_dof.ravel()] = config.drag  # flexcomp joints take no attributes
        self.weld = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "grab")
        self.gripper = model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "gripper")]
        self.camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top")
        self.rest_height = config.radius  # refined by the backend once it has settled a thread

    @property
    def n_nodes(self) -> int:
        return len(self.vertex_body)

    def qpos(self, positions: np.ndarray) -> np.ndarray:
        """Joint positions that put the vertices at `positions` (..., n, 3): -> (..., n, 3) slide values.

        Index a qpos vector with `vertex_qpos` to write them.
        """
        return positions - self.vertex_origin

    def positions(self, qpos: np.ndarray) -> np.ndarray:
        """Vertex positions (..., n, 3) from full qpos vectors (..., nq)."""
        return qpos[..., self.vertex_qpos] + self.vertex_origin


def build_xml(config: MujocoConfig) -> str:
    """The scene's MJCF text with the options of `config` written in (PyMJCF)."""
    from dm_control import mjcf

    if "MJTHREAD_SCENE" in os.environ:
        path = Path(os.environ["MJTHREAD_SCENE"])
        if not path.is_file():
            raise FileNotFoundError(f"MuJoCo scene not found: MJTHREAD_SCENE={path}")
        root = mjcf.from_path(str(path))
    else:
        resource = importlib.resources.files(SCENE[0]) / SCENE[1]
        if not resource.is_file():
            raise FileNotFoundError(f"MuJoCo scene not found: package data {SCENE[0]}/{SCENE[1]} (reinstall mjthread)")
        with importlib.resources.as_file(resource) as path:
            root = mjcf.from_path(str(path))
    root.option.timestep = config.timestep
    thread = root.find("flexcomp", "thread")
    thread.count = [config.n_nodes, 1, 1]
    thread.spacing = [config.spacing, 1, 1]
    thread.radius = config.radius
    thread.mass = config.mass
    thread.pos = [0.0, 0.0, config.radius]
    friction = [config.friction, thread.contact.friction[1], config.rolling_friction]
    thread.contact.friction = friction
    thread.contact.solref = [config.contact_timeconst, 1.0]
    root.find("geom", "table").friction = friction
    thread.edge.solref = [config.edge_timeconst, 1.0]
    thread.elasticity.young = config.young
    thread.elasticity.poisson = config.poisson
    thread.elasticity.damping = config.damping
    root.find("equality", "grab").solref = [config.weld_timeconst, 1.0]
    return root.to_xml_string()
