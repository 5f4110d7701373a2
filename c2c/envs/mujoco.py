"""Gymnasium's v5 MuJoCo tasks with observations as dicts of named values.

``make("halfcheetah")`` wraps ``gymnasium.make("HalfCheetah-v5")``. The action
is the usual ``Box`` array; the observation is a dict of ONE-ELEMENT lists of
plain floats, in exactly the order of the v5 observation vector, so that
``to_vector(obs)`` equals the raw v5 observation.

Every name is derived from the compiled MuJoCo model (joint, body and actuator
names through mujoco's name API), never typed by hand:

* joint positions: ``<joint>`` for slide and hinge joints; positions the task
  leaves out of its observation (HalfCheetah's ``rootx``, Ant's root x and y)
  are left out of the names too;
* joint velocities: ``<joint>_velocity`` (slide), ``<joint>_angular_velocity``
  (hinge);
* a free joint (the torso of Ant and the humanoids): positions ``<joint>_x``,
  ``_y``, ``_z``, orientation quaternion ``<joint>_qw``, ``_qx``, ``_qy``,
  ``_qz``; velocities ``<joint>_x_velocity`` .. ``_z_velocity`` (world frame)
  and ``<joint>_x_angular_velocity`` .. ``_z_angular_velocity`` (body frame);
* per-body blocks (Ant, Humanoid, HumanoidStandup), ``<body>`` being the body
  name, or for an unnamed body its first geom's name without ``_geom``:
  contact forces ``cfrc_ext`` as ``<body>_contact_torque_{x,y,z}`` then
  ``<body>_contact_force_{x,y,z}``; inertias ``cinert`` as
  ``<body>_inertia_{xx,yy,zz,xy,xz,yz}``, ``<body>_mass_com_offset_{x,y,z}``
  (mass times the body's centre of mass relative to its tree's) and
  ``<body>_mass``; centre-of-mass velocities ``cvel`` as
  ``<body>_com_angular_velocity_{x,y,z}`` then ``<body>_com_velocity_{x,y,z}``;
* actuator forces ``qfrc_actuator`` per degree of freedom: ``<joint>_actuator_force``;
* InvertedDoublePendulum: ``<joint>_sin`` / ``<joint>_cos`` of the hinge angles
  and the cart's constraint force ``<joint>_constraint_force``;
* Reacher: ``<joint>_cos`` / ``<joint>_sin`` of the arm angles, the target
  position joints, and ``fingertip_minus_target_{x,y}``.

``info`` carries the v5 info plus ``tick`` (decisions this episode) and
``x_displacement``: the first position coordinate now minus at reset, which
is the root's forward x for the locomotion tasks and the cart's x for the two
pendulums; ``None`` for Reacher, whose arm does not travel.

Rendering is offscreen: this module sets ``MUJOCO_GL`` (on Linux, when unset)
before anything in c2c imports mujoco, to ``egl`` when libEGL loads, else to
``osmesa`` when libOSMesa loads.
"""
from __future__ import annotations

import ctypes
import os
import sys
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import gymnasium as gym      # importing gymnasium does not import mujoco
import numpy as np
from gymnasium import spaces

from c2c.envs import EnvSpec, register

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
FREE_POSITION_PARTS = ("x", "y", "z", "qw", "qx", "qy", "qz")
FREE_VELOCITY_PARTS = ("x_velocity", "y_velocity", "z_velocity",
                       "x_angular_velocity", "y_angular_velocity", "z_angular_velocity")
BALL_POSITION_PARTS = ("qw", "qx", "qy", "qz")
BALL_VELOCITY_PARTS = ("x_angular_velocity", "y_angular_velocity", "z_angular_velocity")
CFRC_EXT_PARTS = ("contact_torque_x", "contact_torque_y", "contact_torque_z",
                  "contact_force_x", "contact_force_y", "contact_force_z")
CINERT_PARTS = ("inertia_xx", "inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz",
                "mass_com_offset_x", "mass_com_offset_y", "mass_com_offset_z", "mass")
CVEL_PARTS = ("com_angular_velocity_x", "com_angular_velocity_y", "com_angular_velocity_z",
              "com_velocity_x", "com_velocity_y", "com_velocity_z")
FREE_JOINT_DOFS = 6                # the humanoids drop these from qfrc_actuator
REACHER_BODIES = ("fingertip", "target")   # Reacher-v5 observes fingertip minus target, x and y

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

_LOCOMOTION = {"forward_reward_weight": 1.0, "reset_noise_scale": 0.1,
               "exclude_current_positions_from_observation": True}
_HEALTHY = {"healthy_reward": 1.0, "terminate_when_unhealthy": True}
_HUMANOID_BLOCKS = {"exclude_current_positions_from_observation": True,
                    "include_cinert_in_observation": True, "include_cvel_in_observation": True,
                    "include_qfrc_actuator_in_observation": True,
                    "include_cfrc_ext_in_observation": True}


@dataclass(frozen=True)
class Task:
    """One v5 task: its id, model file, observation layout and pass-through options."""

    v5_id: str
    xml_file: str                  # v5's default model, under Gymnasium's assets
    summary: str
    layout: str                    # "joints", "ant", "humanoid", "double_pendulum" or "reacher"
    v5_options: dict[str, Any]     # pass-through v5 keyword arguments -> v5 default
    cap: int = DEFAULT_CAP
    excluded_positions: int = 0    # leading qpos the task drops when excluding positions
    tracks_x: bool = True          # qpos[0] is a root or cart x position


TASKS: dict[str, Task] = {
    "halfcheetah": Task("HalfCheetah-v5", "half_cheetah.xml", "planar cheetah, run forward fast",
                        "joints", {**_LOCOMOTION, "ctrl_cost_weight": 0.1}, excluded_positions=1),
    "hopper": Task("Hopper-v5", "hopper.xml", "planar one-legged hopper, hop forward without falling",
                   "joints", {**_LOCOMOTION, **_HEALTHY, "ctrl_cost_weight": 1e-3,
                              "reset_noise_scale": 5e-3}, excluded_positions=1),
    "walker2d": Task("Walker2d-v5", "walker2d_v5.xml", "planar biped, walk forward without falling",
                     "joints", {**_LOCOMOTION, **_HEALTHY, "ctrl_cost_weight": 1e-3,
                                "reset_noise_scale": 5e-3}, excluded_positions=1),
    "swimmer": Task("Swimmer-v5", "swimmer.xml", "three-link swimmer in a viscous fluid, swim forward",
                    "joints", {**_LOCOMOTION, "ctrl_cost_weight": 1e-4}, excluded_positions=2),
    "ant": Task("Ant-v5", "ant.xml", "four-legged ant, walk forward without flipping",
                "ant", {**_LOCOMOTION, **_HEALTHY, "forward_reward_weight": 1,
                        "ctrl_cost_weight": 0.5, "contact_cost_weight": 5e-4,
                        "include_cfrc_ext_in_observation": True}, excluded_positions=2),
    "humanoid": Task("Humanoid-v5", "humanoid.xml", "3D humanoid, walk forward without falling",
                     "humanoid", {**_HUMANOID_BLOCKS, "forward_reward_weight": 1.25,
                                  "ctrl_cost_weight": 0.1, "contact_cost_weight": 5e-7,
                                  "healthy_reward": 5.0, "terminate_when_unhealthy": True,
                                  "reset_noise_scale": 1e-2}, excluded_positions=2),
    "humanoidstandup": Task("HumanoidStandup-v5", "humanoidstandup.xml",
                            "3D humanoid lying on the ground, stand up",
                            "humanoid", {**_HUMANOID_BLOCKS, "uph_cost_weight": 1,
                                         "ctrl_cost_weight": 0.1, "impact_cost_weight": 0.5e-6,
                                         "reset_noise_scale": 1e-2}, excluded_positions=2),
    "invertedpendulum": Task("InvertedPendulum-v5", "inverted_pendulum.xml",
                             "cart-pole, keep the pole upright", "joints",
                             {"reset_noise_scale": 0.01}),
    "inverteddoublependulum": Task("InvertedDoublePendulum-v5", "inverted_double_pendulum.xml",
                                   "cart with a two-link pole, keep the tip high",
                                   "double_pendulum",
                                   {"healthy_reward": 10.0, "reset_noise_scale": 0.1}),
    "reacher": Task("Reacher-v5", "reacher.xml", "two-link arm, bring the fingertip to the target",
                    "reacher", {"reward_dist_weight": 1, "reward_control_weight": 1},
                    cap=REACHER_CAP, tracks_x=False),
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


def _joint_names(model: Any) -> tuple[list[str], list[str]]:
    """Names of every qpos and every qvel entry, by address."""
    import mujoco

    types = mujoco.mjtJoint
    parts = {types.mjJNT_FREE: (FREE_POSITION_PARTS, FREE_VELOCITY_PARTS),
             types.mjJNT_BALL: (BALL_POSITION_PARTS, BALL_VELOCITY_PARTS)}
    positions: list[str | None] = [None] * model.nq
    velocities: list[str | None] = [None] * model.nv
    for joint in range(model.njnt):
        name = _name(model, mujoco.mjtObj.mjOBJ_JOINT, joint) or f"joint{joint}"
        kind = types(int(model.jnt_type[joint]))
        if kind in parts:
            position_parts, velocity_parts = parts[kind]
            position_names = [f"{name}_{part}" for part in position_parts]
            velocity_names = [f"{name}_{part}" for part in velocity_parts]
        elif kind == types.mjJNT_SLIDE:
            position_names, velocity_names = [name], [f"{name}_velocity"]
        else:
            position_names, velocity_names = [name], [f"{name}_angular_velocity"]
        qpos, qvel = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
        positions[qpos:qpos + len(position_names)] = position_names
        velocities[qvel:qvel + len(velocity_names)] = velocity_names
    assert None not in positions and None not in velocities, "a joint coordinate has no name"
    return positions, velocities


def _per_body(model: Any, parts: tuple[str, ...]) -> list[str]:
    """``<body>_<part>`` for every body but the world, in body order."""
    return [f"{_body_name(model, body)}_{part}" for body in range(1, model.nbody) for part in parts]


def _per_dof(model: Any, suffix: str) -> list[str]:
    """``<joint>_<suffix>`` for every degree of freedom (one-dof joints)."""
    import mujoco

    return [f"{_name(model, mujoco.mjtObj.mjOBJ_JOINT, model.dof_jntid[dof])}_{suffix}"
            for dof in range(model.nv)]


def build_names(task: Task, model: Any, options: dict[str, Any]) -> list[str]:
    """The v5 observation's names, in order, for ``task`` built with v5 ``options``."""
    positions, velocities = _joint_names(model)
    if task.layout == "reacher":
        arm = positions[:2]
        return ([f"{joint}_cos" for joint in arm] + [f"{joint}_sin" for joint in arm]
                + positions[2:] + velocities[:2]
                + [f"{REACHER_BODIES[0]}_minus_{REACHER_BODIES[1]}_{axis}" for axis in "xy"])
    if task.layout == "double_pendulum":
        hinges = positions[1:]
        return (positions[:1] + [f"{joint}_sin" for joint in hinges]
                + [f"{joint}_cos" for joint in hinges] + velocities
                + [f"{positions[0]}_constraint_force"])
    if options.get("exclude_current_positions_from_observation", True):
        positions = positions[task.excluded_positions:]
    names = positions + velocities
    if task.layout == "humanoid":
        if options["include_cinert_in_observation"]:
            names += _per_body(model, CINERT_PARTS)
        if options["include_cvel_in_observation"]:
            names += _per_body(model, CVEL_PARTS)
        if options["include_qfrc_actuator_in_observation"]:
            names += _per_dof(model, "actuator_force")[FREE_JOINT_DOFS:]
    if task.layout in ("ant", "humanoid") and options["include_cfrc_ext_in_observation"]:
        names += _per_body(model, CFRC_EXT_PARTS)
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


class MujocoTask(gym.Wrapper):
    """A v5 MuJoCo task whose observations are dicts of named one-element lists.

    ``name`` is a c2c name (``"halfcheetah"``); ``max_steps`` caps an episode
    (truncation); ``render_mode`` is ``None`` or ``"rgb_array"`` (offscreen,
    ``width`` x ``height``); the other keyword arguments are v5 options (see
    ``TASKS``), always passed explicitly so the names and the env agree.
    """

    def __init__(self, name: str, max_steps: int | None = None, render_mode: str | None = None,
                 width: int = DEFAULT_RENDER_SIZE, height: int = DEFAULT_RENDER_SIZE,
                 **v5_options: Any):
        task = TASKS[name]
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {RENDER_MODES}, got {render_mode!r}")
        unknown = sorted(set(v5_options) - set(task.v5_options))
        if unknown:
            raise TypeError(f"{name} has no v5 option(s) {', '.join(unknown)}; "
                            f"its v5 options are: {', '.join(task.v5_options)}")
        self.task_name = name
        self.task = task
        self.max_steps = task.cap if max_steps is None else int(max_steps)
        self.v5_options = {**task.v5_options, **v5_options}
        render = {"render_mode": render_mode, "width": width, "height": height} if render_mode else {}
        super().__init__(gym.make(task.v5_id, max_episode_steps=self.max_steps,
                                  **render, **self.v5_options))
        raw = self.env.unwrapped
        self._data = raw.data
        self.names = tuple(build_names(task, raw.model, self.v5_options))
        size = self.env.observation_space.shape[0]
        if len(self.names) != size or len(set(self.names)) != size:
            raise RuntimeError(
                f"{name}: built {len(self.names)} names ({len(set(self.names))} distinct) for "
                f"the {size} values of {task.v5_id}'s observation under gymnasium "
                f"{gym.__version__}; its layout has changed, update c2c/envs/mujoco.py")
        self.actuators = tuple(actuator_names(raw.model))
        self.observation_space = NamedValues(list(self.names))
        self._template = dict.fromkeys(self.names)
        self._tick = 0
        self._x_at_reset = 0.0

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
            "max_steps": self.max_steps,
            "frame_skip": int(raw.frame_skip),
            "dt": float(raw.dt),
            "action_low": self.action_space.low.tolist(),
            "action_high": self.action_space.high.tolist(),
            "actuators": list(self.actuators),
            "observation_names": len(self.names),
            "v5_options": dict(self.v5_options),
            "x_displacement": "qpos[0] now minus at reset" if self.task.tracks_x else None,
            "gymnasium": gym.__version__,
        }


# ----------------------------------------------------------------------------- helpers


@lru_cache(maxsize=None)
def _cached_names(name: str) -> tuple[str, ...]:
    env = MujocoTask(name)
    env.close()
    return env.names


def observation_names(name: str) -> list[str]:
    """The observation names of task ``name`` with its default options, in order."""
    return list(_cached_names(name))


def to_vector(observation: dict[str, list[float]]) -> np.ndarray:
    """The flat float64 vector of a named observation (equal to the raw v5 observation)."""
    return np.fromiter((value[0] for value in observation.values()), dtype=np.float64,
                       count=len(observation))


def _options(task: Task) -> dict[str, str]:
    options = {
        "max_steps": f"episode cap in decisions (default {task.cap})",
        "render_mode": "None or 'rgb_array' for offscreen frames (default None)",
        "width": f"rendered frame width in pixels (default {DEFAULT_RENDER_SIZE})",
        "height": f"rendered frame height in pixels (default {DEFAULT_RENDER_SIZE})",
    }
    for option, default in task.v5_options.items():
        options[option] = f"{V5_OPTION_MEANINGS[option]} (default {default!r}, as in v5)"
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
