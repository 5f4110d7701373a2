"""Gymnasium's MuJoCo tasks (v5, or v4 on request) with observations as dicts of named values.

``make("halfcheetah")`` wraps ``gymnasium.make("HalfCheetah-v5")``;
``make("halfcheetah", version="v4")`` wraps ``HalfCheetah-v4``, the ids the
paper ran (reference-facts 3b lists what differs). The action is the usual
``Box`` array; the observation is a dict of ONE-ELEMENT lists of plain floats,
in exactly the order of the raw observation vector, so that
``to_vector(obs)`` equals the raw observation.

The names are the paper's (reference-facts 3a), built by rules from the
compiled MuJoCo model (joint, body and degree-of-freedom order through
mujoco's name API) and one small table per task, ``Task.parts`` (the body
part each joint moves, for the tasks whose paper names are part names):

* HalfCheetah, Ant, Humanoid, HumanoidStandup keep the joint names: a slide or
  hinge joint's position is ``<joint>``, its velocity ``<joint>_velocity``
  (slide) or ``<joint>_angular_velocity`` (hinge); a free joint (the root of
  Ant and the humanoids) has ``<joint>_x``, ``_y``, ``_z``,
  ``<joint>_quat_w`` .. ``_quat_z`` and ``<joint>_velocity_{x,y,z}``,
  ``<joint>_angular_velocity_{x,y,z}``. Positions the task leaves out of its
  observation (the root x, and y) are left out of the names too.
* Hopper, Walker2d, Swimmer, the pendulums and Reacher name the body part a
  joint moves (``Task.parts``): a hinge gives ``<part>_angle`` and
  ``<part>_angular_velocity``; a slide along axis a gives ``<part>_a``
  (``<part>_height`` for z) and ``<part>_velocity_a``, or ``<part>_velocity``
  when it is the part's only slide (the cart).
* per-body blocks, for the bodies the observation covers (v5: every body but
  the world; v4: the world too), in body order: ``com_inertia_<body>_<i>``
  (cinert, i = 0..9), ``com_velocity_<body>_<i>`` (cvel, 0..5),
  ``external_contact_force_<body>_<i>`` (cfrc_ext, 0..5); ``<body>`` is the
  body's name or, for an unnamed body, its first geom's name without
  ``_geom``. Actuator forces per degree of freedom:
  ``actuator_force_<that dof's velocity name>`` (v5 leaves out the root's 6).
* InvertedDoublePendulum: ``sin_<pole>_angle``, ``cos_<pole>_angle``, and the
  constraint forces ``constraint_force_<i>`` (v5: 1, v4: one per dof).
* Reacher: ``cos_<joint>_angle``, ``sin_<joint>_angle``, the target position
  (``target_x``, ``target_y``) and ``fingertip_to_target_{x,y}`` (v4 also z).

``info`` carries the Gymnasium info plus ``tick`` (decisions this episode)
and ``x_displacement``: the first position coordinate now minus at reset,
which is the root's forward x for the locomotion tasks and the cart's x for
the two pendulums; ``None`` for Reacher, whose arm does not travel.

Rendering is offscreen: this module sets ``MUJOCO_GL`` (on Linux, when unset)
before anything in c2c imports mujoco, to ``egl`` when libEGL loads, else to
``osmesa`` when libOSMesa loads. MuJoCo's own log file (``MUJOCO_LOG.TXT``,
which it appends to in the current working folder on every warning) is
switched off when the first task is built: warnings still go to the console.
"""
from __future__ import annotations

import ctypes
import os
import sys
import warnings
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import gymnasium as gym      # importing gymnasium does not import mujoco
import numpy as np
from gymnasium import spaces

from c2c.envs import EnvSpec, register
from c2c.errors import UnknownName

# The offscreen OpenGL backends in order of preference, each with the shared
# libraries whose presence makes it usable.
GL_BACKENDS = (("egl", ("libEGL.so.1", "libEGL.so")), ("osmesa", ("libOSMesa.so.8", "libOSMesa.so")))


def _offscreen_gl_backend() -> str:
    """The first backend of ``GL_BACKENDS`` whose library loads (``egl`` if none does)."""
    for backend, libraries in GL_BACKENDS:
        for library in libraries:
            try:
                ctypes.CDLL(library)
            except OSError:
                continue
            return backend
    return GL_BACKENDS[0][0]


# mujoco reads MUJOCO_GL once, when it is first imported: set it before that.
if sys.platform.startswith("linux") and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = _offscreen_gl_backend()

FAMILY = "mujoco"
DEFAULT_CAP = 1000                 # decisions per episode, every task but Reacher
REACHER_CAP = 50
DEFAULT_RENDER_SIZE = 480          # Gymnasium's default frame width and height
RENDER_MODES = (None, "rgb_array")
ASSETS = Path(gym.__file__).parent / "envs" / "mujoco" / "assets"

# Name parts (see the module docstring).
AXES = ("x", "y", "z")
FREE_POSITION_PARTS = ("x", "y", "z", "quat_w", "quat_x", "quat_y", "quat_z")
FREE_VELOCITY_PARTS = tuple(f"velocity_{a}" for a in AXES) + tuple(f"angular_velocity_{a}" for a in AXES)
BALL_POSITION_PARTS = ("quat_w", "quat_x", "quat_y", "quat_z")
BALL_VELOCITY_PARTS = tuple(f"angular_velocity_{a}" for a in AXES)
# Per-body blocks: name prefix -> values per body (the row width of cinert, cvel, cfrc_ext).
BODY_BLOCKS = {"com_inertia": 10, "com_velocity": 6, "external_contact_force": 6}
ACTUATOR_FORCE = "actuator_force"  # actuator_force_<velocity name>, one per observed dof
CONSTRAINT_FORCE = "constraint_force"
FREE_JOINT_DOFS = 6                # v5's humanoids drop these from qfrc_actuator
REACHER_GAP = "fingertip_to_target"   # Reacher observes fingertip minus target (v5: x, y; v4: x, y, z)
VERSIONS = ("v5", "v4")

# Which body part each joint moves, for the tasks whose paper names are part names.
LIMBS = ("thigh", "leg", "foot")
_TORSO_ROOT = {"rootx": "torso", "rootz": "torso", "rooty": "torso"}
HOPPER_PARTS = {**_TORSO_ROOT, **{f"{limb}_joint": limb for limb in LIMBS}}
WALKER_PARTS = {**_TORSO_ROOT, **{f"{limb}_joint": f"right_{limb}" for limb in LIMBS},
                **{f"{limb}_left_joint": f"left_{limb}" for limb in LIMBS}}
SWIMMER_PARTS = {"slider1": "tip", "slider2": "tip", "free_body_rot": "tip",
                 "motor1_rot": "rotor1", "motor2_rot": "rotor2"}
PENDULUM_PARTS = {"slider": "cart", "hinge": "pole"}
DOUBLE_PENDULUM_PARTS = {"slider": "cart", "hinge": "pole1", "hinge2": "pole2"}
REACHER_PARTS = {"joint0": "joint0", "joint1": "joint1", "target_x": "target", "target_y": "target"}

# Documented v5 keyword arguments that c2c passes through, with their meaning.
V5_OPTION_MEANINGS = {
    "reset_noise_scale": "scale of the random perturbation of the initial state",
    "forward_reward_weight": "weight of the forward-velocity reward",
    "ctrl_cost_weight": "weight of the control cost",
    "contact_cost_weight": "weight of the contact-force cost",
    "healthy_reward": "reward per step while healthy (alive bonus)",
    "terminate_when_unhealthy": "end the episode when the robot leaves its healthy range",
    "exclude_current_positions_from_observation":
        "leave the root x (and y) position out of the observation",
    "include_cfrc_ext_in_observation": "observe the per-body external contact forces",
    "include_cinert_in_observation": "observe the per-body inertias",
    "include_cvel_in_observation": "observe the per-body centre-of-mass velocities",
    "include_qfrc_actuator_in_observation": "observe the actuator forces per joint",
    "uph_cost_weight": "weight of the upward-velocity reward",
    "impact_cost_weight": "weight of the contact-impact cost",
    "reward_dist_weight": "weight of the fingertip-to-target distance cost",
    "reward_control_weight": "weight of the control cost",
}
# v4's keyword arguments that v5 renamed (with version="v4" only).
V4_OPTION_MEANINGS = {**V5_OPTION_MEANINGS,
                      "use_contact_forces": "observe the per-body external contact forces (v4's name)"}

_LOCOMOTION = {"forward_reward_weight": 1.0, "reset_noise_scale": 0.1,
               "exclude_current_positions_from_observation": True}
_HEALTHY = {"healthy_reward": 1.0, "terminate_when_unhealthy": True}
_HUMANOID_BLOCKS = {"exclude_current_positions_from_observation": True,
                    "include_cinert_in_observation": True, "include_cvel_in_observation": True,
                    "include_qfrc_actuator_in_observation": True,
                    "include_cfrc_ext_in_observation": True}


@dataclass(frozen=True)
class Task:
    """One task: its v5 id, model file, observation layout, names and pass-through options."""

    v5_id: str
    xml_file: str                  # v5's default model, under Gymnasium's assets
    summary: str
    layout: str                    # "joints", "ant", "humanoid", "double_pendulum" or "reacher"
    v5_options: dict[str, Any]     # pass-through v5 keyword arguments -> v5 default
    v4_options: dict[str, Any] = field(default_factory=dict)   # the same for the v4 id
    parts: dict[str, str] | None = None   # joint -> body part it moves (None: names follow the joints)
    cap: int = DEFAULT_CAP
    excluded_positions: int = 0    # leading qpos the task drops when excluding positions
    tracks_x: bool = True          # qpos[0] is a root or cart x position

    def gym_id(self, version: str = "v5") -> str:
        return self.v5_id.removesuffix("-v5") + f"-{version}"

    def options(self, version: str = "v5") -> dict[str, Any]:
        return self.v5_options if version == "v5" else self.v4_options


_V4_LOCOMOTION = {"forward_reward_weight": 1.0, "reset_noise_scale": 0.1,
                  "exclude_current_positions_from_observation": True}

TASKS: dict[str, Task] = {
    "halfcheetah": Task("HalfCheetah-v5", "half_cheetah.xml", "planar cheetah, run forward fast",
                        "joints", {**_LOCOMOTION, "ctrl_cost_weight": 0.1},
                        {**_V4_LOCOMOTION, "ctrl_cost_weight": 0.1}, excluded_positions=1),
    "hopper": Task("Hopper-v5", "hopper.xml", "planar one-legged hopper, hop forward without falling",
                   "joints", {**_LOCOMOTION, **_HEALTHY, "ctrl_cost_weight": 1e-3,
                              "reset_noise_scale": 5e-3},
                   {**_V4_LOCOMOTION, **_HEALTHY, "ctrl_cost_weight": 1e-3, "reset_noise_scale": 5e-3},
                   parts=HOPPER_PARTS, excluded_positions=1),
    "walker2d": Task("Walker2d-v5", "walker2d_v5.xml", "planar biped, walk forward without falling",
                     "joints", {**_LOCOMOTION, **_HEALTHY, "ctrl_cost_weight": 1e-3,
                                "reset_noise_scale": 5e-3},
                     {**_V4_LOCOMOTION, **_HEALTHY, "ctrl_cost_weight": 1e-3, "reset_noise_scale": 5e-3},
                     parts=WALKER_PARTS, excluded_positions=1),
    "swimmer": Task("Swimmer-v5", "swimmer.xml", "three-link swimmer in a viscous fluid, swim forward",
                    "joints", {**_LOCOMOTION, "ctrl_cost_weight": 1e-4},
                    {**_V4_LOCOMOTION, "ctrl_cost_weight": 1e-4}, parts=SWIMMER_PARTS, excluded_positions=2),
    "ant": Task("Ant-v5", "ant.xml", "four-legged ant, walk forward without flipping",
                "ant", {**_LOCOMOTION, **_HEALTHY, "forward_reward_weight": 1,
                        "ctrl_cost_weight": 0.5, "contact_cost_weight": 5e-4,
                        "include_cfrc_ext_in_observation": True},
                {**_HEALTHY, "ctrl_cost_weight": 0.5, "use_contact_forces": False, "contact_cost_weight": 5e-4,
                 "reset_noise_scale": 0.1, "exclude_current_positions_from_observation": True},
                excluded_positions=2),
    "humanoid": Task("Humanoid-v5", "humanoid.xml", "3D humanoid, walk forward without falling",
                     "humanoid", {**_HUMANOID_BLOCKS, "forward_reward_weight": 1.25,
                                  "ctrl_cost_weight": 0.1, "contact_cost_weight": 5e-7,
                                  "healthy_reward": 5.0, "terminate_when_unhealthy": True,
                                  "reset_noise_scale": 1e-2},
                     {"forward_reward_weight": 1.25, "ctrl_cost_weight": 0.1, "healthy_reward": 5.0,
                      "terminate_when_unhealthy": True, "reset_noise_scale": 1e-2,
                      "exclude_current_positions_from_observation": True}, excluded_positions=2),
    "humanoidstandup": Task("HumanoidStandup-v5", "humanoidstandup.xml",
                            "3D humanoid lying on the ground, stand up",
                            "humanoid", {**_HUMANOID_BLOCKS, "uph_cost_weight": 1,
                                         "ctrl_cost_weight": 0.1, "impact_cost_weight": 0.5e-6,
                                         "reset_noise_scale": 1e-2}, excluded_positions=2),
    "invertedpendulum": Task("InvertedPendulum-v5", "inverted_pendulum.xml",
                             "cart-pole, keep the pole upright", "joints",
                             {"reset_noise_scale": 0.01}, parts=PENDULUM_PARTS),
    "inverteddoublependulum": Task("InvertedDoublePendulum-v5", "inverted_double_pendulum.xml",
                                   "cart with a two-link pole, keep the tip high",
                                   "double_pendulum",
                                   {"healthy_reward": 10.0, "reset_noise_scale": 0.1},
                                   parts=DOUBLE_PENDULUM_PARTS),
    "reacher": Task("Reacher-v5", "reacher.xml", "two-link arm, bring the fingertip to the target",
                    "reacher", {"reward_dist_weight": 1, "reward_control_weight": 1},
                    parts=REACHER_PARTS, cap=REACHER_CAP, tracks_x=False),
}


# ----------------------------------------------------------------------------- names


def _name(model: Any, kind: Any, index: int) -> str | None:
    import mujoco

    return mujoco.mj_id2name(model, kind, index) or None


def _body_name(model: Any, body: int) -> str:
    """The body's name; for an unnamed body its first named geom without ``_geom``."""
    import mujoco

    name = _name(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if name:
        return name
    first = model.body_geomadr[body]
    for geom in range(first, first + model.body_geomnum[body]):
        geom_name = _name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
        if geom_name:
            return geom_name.removesuffix("_geom")
    return f"body{body}"


def _slide_axis(model: Any, joint: int) -> str:
    return AXES[int(np.argmax(np.abs(model.jnt_axis[joint])))]


def _joint_names(model: Any, parts: dict[str, str] | None = None) -> tuple[list[str], list[str]]:
    """Names of every qpos and every qvel entry, by address (``parts``: see the module docstring)."""
    import mujoco

    types = mujoco.mjtJoint
    multi = {types.mjJNT_FREE: (FREE_POSITION_PARTS, FREE_VELOCITY_PARTS),
             types.mjJNT_BALL: (BALL_POSITION_PARTS, BALL_VELOCITY_PARTS)}
    joints = [_name(model, mujoco.mjtObj.mjOBJ_JOINT, joint) or f"joint{joint}" for joint in range(model.njnt)]
    kinds = [types(int(model.jnt_type[joint])) for joint in range(model.njnt)]
    slides_per_part: dict[str, int] = {}
    if parts is not None:
        for name, kind in zip(joints, kinds):
            if kind == types.mjJNT_SLIDE:
                slides_per_part[parts[name]] = slides_per_part.get(parts[name], 0) + 1
    positions: list[str | None] = [None] * model.nq
    velocities: list[str | None] = [None] * model.nv
    for joint, (name, kind) in enumerate(zip(joints, kinds)):
        if kind in multi:
            position_parts, velocity_parts = multi[kind]
            position_names = [f"{name}_{part}" for part in position_parts]
            velocity_names = [f"{name}_{part}" for part in velocity_parts]
        elif parts is None:
            suffix = "velocity" if kind == types.mjJNT_SLIDE else "angular_velocity"
            position_names, velocity_names = [name], [f"{name}_{suffix}"]
        elif kind == types.mjJNT_SLIDE:
            part, axis = parts[name], _slide_axis(model, joint)
            position_names = [f"{part}_height" if axis == "z" else f"{part}_{axis}"]
            velocity_names = [f"{part}_velocity_{axis}" if slides_per_part[part] > 1 else f"{part}_velocity"]
        else:
            position_names, velocity_names = [f"{parts[name]}_angle"], [f"{parts[name]}_angular_velocity"]
        qpos, qvel = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
        positions[qpos:qpos + len(position_names)] = position_names
        velocities[qvel:qvel + len(velocity_names)] = velocity_names
    assert None not in positions and None not in velocities, "a joint coordinate has no name"
    return positions, velocities


def _per_body(model: Any, prefix: str, first_body: int) -> list[str]:
    """``<prefix>_<body>_<i>`` for the bodies from ``first_body`` on, in body order."""
    return [f"{prefix}_{_body_name(model, body)}_{i}"
            for body in range(first_body, model.nbody) for i in range(BODY_BLOCKS[prefix])]


def build_names(task: Task, model: Any, options: dict[str, Any], version: str = "v5") -> list[str]:
    """The paper's names of the observation, in order, for ``task`` built with ``options``."""
    positions, velocities = _joint_names(model, task.parts)
    v5 = version == "v5"
    first_body = 1 if v5 else 0              # v4 observes the world body's (zero) rows too
    if task.layout == "reacher":
        arm = positions[:2]
        return ([f"cos_{joint}" for joint in arm] + [f"sin_{joint}" for joint in arm]
                + positions[2:] + velocities[:2] + [f"{REACHER_GAP}_{axis}" for axis in AXES[:2 if v5 else 3]])
    if task.layout == "double_pendulum":
        poles = positions[1:]
        return (positions[:1] + [f"sin_{pole}" for pole in poles] + [f"cos_{pole}" for pole in poles]
                + velocities + [f"{CONSTRAINT_FORCE}_{i}" for i in range(1 if v5 else model.nv)])
    if options.get("exclude_current_positions_from_observation", True):
        positions = positions[task.excluded_positions:]
    names = positions + velocities
    if task.layout == "humanoid":            # v4 always observes every block
        if not v5 or options["include_cinert_in_observation"]:
            names += _per_body(model, "com_inertia", first_body)
        if not v5 or options["include_cvel_in_observation"]:
            names += _per_body(model, "com_velocity", first_body)
        if not v5 or options["include_qfrc_actuator_in_observation"]:
            names += [f"{ACTUATOR_FORCE}_{v}" for v in velocities[FREE_JOINT_DOFS if v5 else 0:]]
        if not v5 or options["include_cfrc_ext_in_observation"]:
            names += _per_body(model, "external_contact_force", first_body)
    if task.layout == "ant" and options["include_cfrc_ext_in_observation" if v5 else "use_contact_forces"]:
        names += _per_body(model, "external_contact_force", first_body)
    return names


def actuator_names(model: Any) -> list[str]:
    """Each actuator's name, or the name of the joint it drives when it has none."""
    import mujoco

    names = []
    for actuator in range(model.nu):
        name = _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
        if name is None and model.actuator_trntype[actuator] == mujoco.mjtTrn.mjTRN_JOINT:
            name = _name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[actuator][0])
        names.append(name or f"actuator{actuator}")
    return names


RENDERED_FLOOR_HALF_SIZE = 1000.0   # metres: wider than any run of 1,000 steps (HalfCheetah: about 200 m)


def _widen_floor(model) -> None:
    """Draw the floor planes (almost) without end, so a fast runner never leaves the drawn floor.

    Only rendering changes: MuJoCo treats a plane as infinite in collisions whatever its
    size, which sets only how far it is drawn (and its grid). Done for rendering envs only.
    """
    import mujoco
    for geom in range(model.ngeom):
        if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_PLANE and model.geom_size[geom][0] > 0:
            scale = RENDERED_FLOOR_HALF_SIZE / model.geom_size[geom][0]
            model.geom_size[geom][0] = model.geom_size[geom][1] = RENDERED_FLOOR_HALF_SIZE
            material = model.geom_matid[geom]
            if material >= 0 and not model.mat_texuniform[material]:
                model.mat_texrepeat[material] *= scale          # the same checker squares, drawn further


def _describe_actions(xml_file: str) -> str:
    """One line such as ``6 torques in [-1, 1]: bthigh, ...``, read from the model file.

    Read with an XML parser rather than mujoco so that registering stays cheap;
    the tests check it against the compiled model.
    """
    root = ElementTree.parse(ASSETS / xml_file).getroot()
    joint_types = {j.get("name"): j.get("type", "hinge") for j in root.iter("joint")}
    default_ranges = {d.tag: d.get("ctrlrange") for d in root.findall("default/*")}
    names, ranges, kinds = [], set(), set()
    for actuator in root.find("actuator"):
        names.append(actuator.get("name") or actuator.get("joint"))
        ranges.add(actuator.get("ctrlrange") or default_ranges.get(actuator.tag))
        kinds.add("forces" if joint_types.get(actuator.get("joint")) == "slide" else "torques")
    kind = kinds.pop() if len(kinds) == 1 else "controls"
    if len(names) == 1:
        kind = kind[:-1]
    bounds = ", ".join(", ".join(f"{float(v):g}" for v in r.split()) for r in sorted(ranges))
    return f"{len(names)} {kind} in [{bounds}]: {', '.join(names)}"


# ----------------------------------------------------------------------------- space and env


class NamedValues(spaces.Space):
    """Dicts mapping each of ``names``, in order, to a one-element list of a float."""

    def __init__(self, names: list[str], seed: int | None = None):
        self.names = tuple(names)
        super().__init__(shape=None, dtype=None, seed=seed)

    def sample(self, mask: Any = None, probability: Any = None) -> dict[str, list[float]]:
        values = self.np_random.standard_normal(len(self.names))
        return dict(zip(self.names, values.reshape(-1, 1).tolist()))

    def contains(self, x: Any) -> bool:
        return (isinstance(x, dict) and tuple(x) == self.names
                and all(isinstance(v, list) and len(v) == 1 and isinstance(v[0], float)
                        for v in x.values()))

    @property
    def is_np_flattenable(self) -> bool:
        return False

    def __repr__(self) -> str:
        return f"NamedValues({len(self.names)} names)"

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, NamedValues) and other.names == self.names


def quiet_mujoco_log() -> None:
    """Keep MuJoCo from appending to ``MUJOCO_LOG.TXT`` in the working folder (console output stays).

    MuJoCo writes every warning and error to that file, relative to the
    process's current folder, unless its log configuration says otherwise
    (``mjLogConfig.logto_file``, mujoco >= 3.4); older bindings get a warning
    handler that prints instead, which also replaces the file.
    """
    import mujoco

    if hasattr(mujoco, "MjLogConfig"):
        config = mujoco.MjLogConfig.get()
        if config.logto_file:
            config.logto_file = False
            config.set()
    elif mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(lambda message: print(f"WARNING: {message}", file=sys.stderr))


class MujocoTask(gym.Wrapper):
    """A MuJoCo task whose observations are dicts of named one-element lists.

    ``name`` is a c2c name (``"halfcheetah"``); ``version`` is ``"v5"`` (the
    default) or ``"v4"`` (the ids the paper ran); ``max_steps`` caps an
    episode (truncation); ``render_mode`` is ``None`` or ``"rgb_array"``
    (offscreen, ``width`` x ``height``); the other keyword arguments are that
    version's options (see ``TASKS``), always passed explicitly so the names
    and the env agree.
    """

    def __init__(self, name: str, max_steps: int | None = None, render_mode: str | None = None,
                 width: int = DEFAULT_RENDER_SIZE, height: int = DEFAULT_RENDER_SIZE,
                 version: str = "v5", **options: Any):
        if name not in TASKS:
            raise UnknownName(f"unknown MuJoCo task {name!r}; the tasks are: {', '.join(sorted(TASKS))}")
        task = TASKS[name]
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {RENDER_MODES}, got {render_mode!r}")
        if version not in VERSIONS:
            raise ValueError(f"version must be one of {VERSIONS}, got {version!r}")
        allowed = task.options(version)
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise TypeError(f"{name} has no {version} option(s) {', '.join(unknown)}; "
                            f"its {version} options are: {', '.join(allowed) or 'none'}")
        self.task_name = name
        self.task = task
        self.version = version
        self.gym_id = task.gym_id(version)
        self.max_steps = task.cap if max_steps is None else int(max_steps)
        self.options = {**allowed, **options}
        render = {"render_mode": render_mode, "width": width, "height": height} if render_mode else {}
        quiet_mujoco_log()
        with warnings.catch_warnings():     # v4 was asked for: Gymnasium's "out of date" note is noise
            warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
            env = gym.make(self.gym_id, max_episode_steps=self.max_steps, **render, **self.options)
        super().__init__(env)
        raw = self.env.unwrapped
        self._data = raw.data
        self.names = tuple(build_names(task, raw.model, self.options, version))
        size = self.env.observation_space.shape[0]
        if len(self.names) != size or len(set(self.names)) != size:
            raise RuntimeError(
                f"{name}: built {len(self.names)} names ({len(set(self.names))} distinct) for "
                f"the {size} values of {self.gym_id}'s observation under gymnasium "
                f"{gym.__version__}; its layout has changed, update c2c/envs/mujoco.py")
        self.actuators = tuple(actuator_names(raw.model))
        if render_mode:
            _widen_floor(raw.model)
        self.observation_space = NamedValues(list(self.names))
        self._template = dict.fromkeys(self.names)
        self._tick = 0
        self._x_at_reset = 0.0

    @property
    def cap(self) -> int:
        """The episode cap in steps (the ``max_steps`` option)."""
        return self.max_steps

    @property
    def v5_options(self) -> dict[str, Any]:
        """The v5 options in force (empty for a v4 env)."""
        return self.options if self.version == "v5" else {}

    def _named(self, observation: np.ndarray) -> dict[str, list[float]]:
        # A copy of a presized dict, updated: faster than a comprehension on 348 values.
        named = self._template.copy()
        named.update(zip(self.names, observation.reshape(-1, 1).tolist()))
        return named

    def _x_displacement(self) -> float | None:
        return float(self._data.qpos[0]) - self._x_at_reset if self.task.tracks_x else None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        self._tick = 0
        self._x_at_reset = float(self._data.qpos[0])
        info["tick"] = 0
        info["x_displacement"] = self._x_displacement()
        return self._named(observation), info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._tick += 1
        info["tick"] = self._tick
        info["x_displacement"] = self._x_displacement()
        return self._named(observation), float(reward), terminated, truncated, info

    def render(self):
        try:
            return self.env.render()
        except Exception as error:  # the GL backend's errors have no common base class
            raise RuntimeError(
                f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}; "
                "set MUJOCO_GL=egl or osmesa (Debian: libosmesa6) before importing c2c") from error

    def protocol(self) -> dict[str, Any]:
        """This task's protocol constants, JSON-able, for run records."""
        raw = self.env.unwrapped
        return {
            "family": FAMILY,
            "env": self.task_name,
            "v5_id": self.task.v5_id,
            "version": self.version,
            "gym_id": self.gym_id,
            "max_steps": self.max_steps,
            "frame_skip": int(raw.frame_skip),
            "dt": float(raw.dt),
            "action_low": self.action_space.low.tolist(),
            "action_high": self.action_space.high.tolist(),
            "actuators": list(self.actuators),
            "observation_names": len(self.names),
            f"{self.version}_options": dict(self.options),
            "x_displacement": "qpos[0] now minus at reset" if self.task.tracks_x else None,
            "gymnasium": gym.__version__,
        }


# ----------------------------------------------------------------------------- helpers


@lru_cache(maxsize=None)
def _cached_names(name: str, version: str) -> tuple[str, ...]:
    env = MujocoTask(name, version=version)
    env.close()
    return env.names


def observation_names(name: str, version: str = "v5") -> list[str]:
    """The observation names of task ``name`` with its default options, in order."""
    return list(_cached_names(name, version))


def to_vector(observation: dict[str, list[float]]) -> np.ndarray:
    """The flat float64 vector of a named observation (equal to the raw observation)."""
    return np.fromiter((value[0] for value in observation.values()), dtype=np.float64,
                       count=len(observation))


def _options(task: Task) -> dict[str, str]:
    options = {
        "max_steps": f"episode cap in decisions (default {task.cap})",
        "render_mode": "None or 'rgb_array' for offscreen frames (default None)",
        "width": f"rendered frame width in pixels (default {DEFAULT_RENDER_SIZE})",
        "height": f"rendered frame height in pixels (default {DEFAULT_RENDER_SIZE})",
        "version": (f"'v5' (default) or 'v4': {task.gym_id('v4')}, as the paper ran; v4 takes its own "
                    f"options: {', '.join(f'{k}={v!r}' for k, v in task.v4_options.items()) or 'none'}"),
    }
    for option, default in task.v5_options.items():
        options[option] = f"{V5_OPTION_MEANINGS[option]} (default {default!r}, as in v5)"
    for option, default in task.v4_options.items():
        if option not in options:
            options[option] = f"{V4_OPTION_MEANINGS[option]} (with version='v4' only; default {default!r})"
    return options


def _register_all() -> None:
    for name, task in TASKS.items():
        register(EnvSpec(
            name=name,
            family=FAMILY,
            summary=f"{task.v5_id}: {task.summary}",
            actions=(_describe_actions(task.xml_file),),
            options=_options(task),
            factory=lambda _name=name, **options: MujocoTask(_name, **options),
        ))


_register_all()
