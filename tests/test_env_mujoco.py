"""The named MuJoCo envs against Gymnasium's raw v5 (and v4) envs, run side by side."""
from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
import warnings

# c2c.envs.mujoco first: it sets MUJOCO_GL, which mujoco reads when first imported.
from c2c.envs.mujoco import TASKS, VERSIONS, MujocoTask, actuator_names, observation_names, to_vector

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from gymnasium.envs.registration import load_env_creator  # noqa: E402

from c2c.envs import make, spec  # noqa: E402

NAMES = list(TASKS)
HALFCHEETAH_FIRST = ["rootz", "rooty", "bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot",
                     "rootx_velocity", "rootz_velocity", "rooty_angular_velocity",
                     "bthigh_angular_velocity"]
SEED = 7
STEPS = 25

# The paper's names (reference-facts 3a), copied from there: the first names of every task.
_HUMANOID_JOINTS = ("abdomen_z abdomen_y abdomen_x right_hip_x right_hip_z right_hip_y right_knee left_hip_x "
                    "left_hip_z left_hip_y left_knee right_shoulder1 right_shoulder2 right_elbow left_shoulder1 "
                    "left_shoulder2 left_elbow").split()
_HUMANOID_FIRST = (["root_z", "root_quat_w", "root_quat_x", "root_quat_y", "root_quat_z", *_HUMANOID_JOINTS]
                   + [f"root_velocity_{a}" for a in "xyz"] + [f"root_angular_velocity_{a}" for a in "xyz"]
                   + [f"{j}_angular_velocity" for j in _HUMANOID_JOINTS])
PAPER_FIRST = {
    "hopper": "torso_height torso_angle thigh_angle leg_angle foot_angle torso_velocity_x torso_velocity_z "
              "torso_angular_velocity thigh_angular_velocity leg_angular_velocity foot_angular_velocity".split(),
    "halfcheetah": "rootz rooty bthigh bshin bfoot fthigh fshin ffoot rootx_velocity rootz_velocity "
                   "rooty_angular_velocity bthigh_angular_velocity bshin_angular_velocity bfoot_angular_velocity "
                   "fthigh_angular_velocity fshin_angular_velocity ffoot_angular_velocity".split(),
    "walker2d": "torso_height torso_angle right_thigh_angle right_leg_angle right_foot_angle left_thigh_angle "
                "left_leg_angle left_foot_angle torso_velocity_x torso_velocity_z torso_angular_velocity "
                "right_thigh_angular_velocity right_leg_angular_velocity right_foot_angular_velocity "
                "left_thigh_angular_velocity left_leg_angular_velocity left_foot_angular_velocity".split(),
    "swimmer": "tip_angle rotor1_angle rotor2_angle tip_velocity_x tip_velocity_y tip_angular_velocity "
               "rotor1_angular_velocity rotor2_angular_velocity".split(),
    "ant": "root_z root_quat_w root_quat_x root_quat_y root_quat_z hip_1 ankle_1 hip_2 ankle_2 hip_3 ankle_3 hip_4 "
           "ankle_4 root_velocity_x root_velocity_y root_velocity_z root_angular_velocity_x root_angular_velocity_y "
           "root_angular_velocity_z hip_1_angular_velocity ankle_1_angular_velocity hip_2_angular_velocity "
           "ankle_2_angular_velocity hip_3_angular_velocity ankle_3_angular_velocity hip_4_angular_velocity "
           "ankle_4_angular_velocity".split(),
    "humanoid": _HUMANOID_FIRST,
    "humanoidstandup": _HUMANOID_FIRST,
    "invertedpendulum": "cart_x pole_angle cart_velocity pole_angular_velocity".split(),
    "inverteddoublependulum": "cart_x sin_pole1_angle sin_pole2_angle cos_pole1_angle cos_pole2_angle cart_velocity "
                              "pole1_angular_velocity pole2_angular_velocity constraint_force_0".split(),
    "reacher": "cos_joint0_angle cos_joint1_angle sin_joint0_angle sin_joint1_angle target_x target_y "
               "joint0_angular_velocity joint1_angular_velocity fingertip_to_target_x fingertip_to_target_y".split(),
}
# What v4 adds at the end (reference-facts 3a); sizes of the default observation per version.
V4_EXTRA = {"inverteddoublependulum": ["constraint_force_1", "constraint_force_2"],
            "reacher": ["fingertip_to_target_z"]}
SIZES = {"v5": {"hopper": 11, "halfcheetah": 17, "walker2d": 17, "swimmer": 8, "ant": 105, "humanoid": 348,
                "humanoidstandup": 348, "invertedpendulum": 4, "inverteddoublependulum": 9, "reacher": 10},
         "v4": {"hopper": 11, "halfcheetah": 17, "walker2d": 17, "swimmer": 8, "ant": 27, "humanoid": 376,
                "humanoidstandup": 376, "invertedpendulum": 4, "inverteddoublependulum": 11, "reacher": 11}}
HUMANOID_BODIES = ("torso lwaist pelvis right_thigh right_shin right_foot left_thigh left_shin left_foot "
                   "right_upper_arm right_lower_arm left_upper_arm left_lower_arm").split()


def _actions(env: gym.Env, count: int, seed: int = 0) -> list[np.ndarray]:
    space = env.action_space
    rng = np.random.default_rng(seed)
    return [rng.uniform(space.low, space.high).astype(space.dtype) for _ in range(count)]


@pytest.fixture(scope="module", params=NAMES)
def pair(request):
    """(task name, c2c env, raw v5 env), closed after the module."""
    name = request.param
    named, raw = make(name), gym.make(TASKS[name].v5_id)
    yield name, named, raw
    named.close()
    raw.close()


def _raw(name: str, version: str = "v5", **options) -> gym.Env:
    with warnings.catch_warnings():          # v4: Gymnasium's "out of date" note
        warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
        return gym.make(TASKS[name].gym_id(version), **options)


@pytest.fixture(scope="module", params=[(n, v) for v in VERSIONS for n in NAMES], ids=lambda p: f"{p[0]}-{p[1]}")
def any_pair(request):
    """(task name, c2c env, raw env) for every task on v5 and on v4, closed after the module."""
    name, version = request.param
    named, raw = make(name, version=version), _raw(name, version)
    yield name, named, raw
    named.close()
    raw.close()


def test_values_equal_raw_v5_observation_in_order(any_pair):
    name, named, raw = any_pair
    assert len(named.names) == len(set(named.names)) == raw.observation_space.shape[0]
    obs, info = named.reset(seed=SEED)
    raw_obs, _ = raw.reset(seed=SEED)
    assert list(obs) == list(named.names) and named.observation_space.contains(obs)
    assert np.array_equal(to_vector(obs), raw_obs) and info["tick"] == 0
    for tick, action in enumerate(_actions(raw, STEPS), start=1):
        obs, reward, terminated, truncated, info = named.step(action)
        raw_obs, raw_reward, raw_terminated, raw_truncated, _ = raw.step(action)
        assert all(type(v) is list and len(v) == 1 and type(v[0]) is float for v in obs.values())
        assert np.array_equal(np.array([v[0] for v in obs.values()]), raw_obs), f"{name} tick {tick}"
        assert (reward, terminated, truncated) == (raw_reward, raw_terminated, raw_truncated)
        assert info["tick"] == tick
        if terminated:
            break


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_names_are_the_papers(name, version):
    names = observation_names(name, version)
    raw = _raw(name, version)
    size = raw.observation_space.shape[0]
    raw.close()
    assert len(names) == size == SIZES[version][name] and len(set(names)) == size
    first = PAPER_FIRST[name] + (V4_EXTRA.get(name, []) if version == "v4" else [])
    assert names[:len(first)] == first
    if name in ("humanoid", "humanoidstandup"):
        bodies = (["world"] if version == "v4" else []) + HUMANOID_BODIES
        velocities = first[22:45] if version == "v4" else first[28:45]   # v4 also lists the 6 root ones
        rest = ([f"com_inertia_{b}_{i}" for b in bodies for i in range(10)]
                + [f"com_velocity_{b}_{i}" for b in bodies for i in range(6)]
                + [f"actuator_force_{v}" for v in velocities]
                + [f"external_contact_force_{b}_{i}" for b in bodies for i in range(6)])
        assert names[45:] == rest
        assert "actuator_force_abdomen_z_angular_velocity" in names
    elif name == "ant" and version == "v5":
        assert names[27:33] == [f"external_contact_force_torso_{i}" for i in range(6)] and len(names[27:]) == 78
    else:
        assert names == first


def test_halfcheetah_names_are_the_published_ones():
    names = observation_names("halfcheetah")
    assert names[:len(HALFCHEETAH_FIRST)] == HALFCHEETAH_FIRST
    assert "rootx" not in names and len(names) == 17


def test_included_positions_and_blocks_follow_the_v5_options():
    env = make("halfcheetah", exclude_current_positions_from_observation=False)
    raw = gym.make("HalfCheetah-v5", exclude_current_positions_from_observation=False)
    assert env.names[0] == "rootx"
    assert np.array_equal(to_vector(env.reset(seed=1)[0]), raw.reset(seed=1)[0])
    lean = make("humanoid", include_cinert_in_observation=False, include_cvel_in_observation=False)
    assert len(lean.names) == gym.make("Humanoid-v5", include_cinert_in_observation=False,
                                       include_cvel_in_observation=False).observation_space.shape[0]
    assert not any(n.startswith(("com_inertia", "com_velocity")) for n in lean.names)
    assert make("hopper", exclude_current_positions_from_observation=False).names[:2] == ("torso_x", "torso_height")
    assert make("swimmer", exclude_current_positions_from_observation=False).names[:3] == ("tip_x", "tip_y",
                                                                                           "tip_angle")
    ant = make("ant", version="v4", use_contact_forces=True)
    assert len(ant.names) == _raw("ant", "v4", use_contact_forces=True).observation_space.shape[0] == 111
    assert ant.names[27] == "external_contact_force_world_0"        # v4 observes the world body too


def test_ant_unnamed_bodies_get_geom_names():
    names = observation_names("ant")
    assert "external_contact_force_left_ankle_5" in names and not any("None" in n for n in names)


def test_x_displacement_is_the_change_of_qpos0_since_reset():
    env = make("halfcheetah")
    _, info = env.reset(seed=SEED)
    x0 = float(env.unwrapped.data.qpos[0])
    assert info["x_displacement"] == 0.0
    for action in _actions(env, 30):
        _, _, _, _, info = env.step(action)
    moved = float(env.unwrapped.data.qpos[0]) - x0
    assert info["x_displacement"] == pytest.approx(moved, abs=1e-12) and moved != 0.0
    assert info["x_position"] == pytest.approx(x0 + moved)   # the v5 info is kept


def test_reacher_has_no_x_displacement_and_truncates_at_50():
    env = make("reacher")
    env.reset(seed=SEED)
    for tick, action in enumerate(_actions(env, 50), start=1):
        _, _, terminated, truncated, info = env.step(action)
        assert info["x_displacement"] is None and not terminated
        assert truncated == (tick == 50)
    assert env.protocol()["max_steps"] == 50


def test_default_cap_is_1000_steps():
    # Swimmer never terminates and steps fast, so the default cap runs in a blink.
    env = make("swimmer")
    env.reset(seed=SEED)
    for tick, action in enumerate(_actions(env, 1000), start=1):
        _, _, terminated, truncated, _ = env.step(action)
        assert not terminated and truncated == (tick == 1000)
    assert all(TASKS[n].cap == 1000 for n in NAMES if n != "reacher")


def test_max_steps_option_caps_an_episode():
    env = make("halfcheetah", max_steps=5)
    env.reset(seed=SEED)
    flags = [env.step(action)[3] for action in _actions(env, 5)]
    assert flags == [False] * 4 + [True]


def test_same_seed_same_episode_other_seed_other_episode():
    def rollout(seed):
        env = make("hopper")
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for action in _actions(env, 20):
            obs, reward, terminated, _, _ = env.step(action)
            trace.append((obs, reward))
            if terminated:
                break
        return trace

    assert rollout(3) == rollout(3)
    assert rollout(3) != rollout(4)


def test_v5_options_pass_through_with_the_v5_defaults():
    for name, task in TASKS.items():
        signature = inspect.signature(load_env_creator(gym.spec(task.v5_id).entry_point))
        assert signature.parameters["xml_file"].default == task.xml_file
        for option, default in task.v5_options.items():
            assert signature.parameters[option].default == default, (name, option)
        v4 = inspect.signature(load_env_creator(gym.spec(task.gym_id("v4")).entry_point)).parameters
        for option, default in task.v4_options.items():
            assert v4[option].default == default, (name, "v4", option)
        # every documented v4 option c2c knows of is passed through (ranges and the model file are not)
        assert {k for k in v4 if k in ("use_contact_forces", *task.v5_options)} == set(task.v4_options), name
        options = spec(name).options
        assert {"max_steps", "render_mode", "width", "height", "version", *task.v5_options,
                *task.v4_options} == set(options)
        assert ("reset_noise_scale" in options) == ("reset_noise_scale" in signature.parameters)
    quiet = make("invertedpendulum", reset_noise_scale=0.0)
    obs, _ = quiet.reset(seed=SEED)
    assert to_vector(obs).tolist() == [0.0, 0.0, 0.0, 0.0]
    with pytest.raises(TypeError, match="reset_noise_scale"):
        make("reacher", reset_noise_scale=0.1)
    with pytest.raises(TypeError, match="its v4 options are: none"):
        make("reacher", version="v4", reward_dist_weight=1)
    with pytest.raises(ValueError, match="version must be one of"):
        make("hopper", version="v3")


def test_action_description_and_protocol_match_the_model(pair):
    name, named, raw = pair
    model = named.unwrapped.model
    description = spec(name).actions[0]
    listed = description.split(": ", 1)[1].split(", ")
    assert listed == actuator_names(model) == list(named.protocol()["actuators"])
    low, high = raw.action_space.low, raw.action_space.high
    assert description.startswith(f"{model.nu} ") and f"[{low[0]:g}, {high[0]:g}]" in description
    protocol = json.loads(json.dumps(named.protocol()))
    assert protocol["v5_id"] == TASKS[name].v5_id == protocol["gym_id"] and protocol["version"] == "v5"
    assert protocol["observation_names"] == raw.observation_space.shape[0]
    assert protocol["frame_skip"] == raw.unwrapped.frame_skip
    assert protocol["dt"] == pytest.approx(model.opt.timestep * raw.unwrapped.frame_skip)
    assert protocol["action_low"] == low.tolist() and protocol["action_high"] == high.tolist()


def test_bad_render_mode_is_refused():
    with pytest.raises(ValueError, match="rgb_array"):
        MujocoTask("hopper", render_mode="human")


def test_rgb_array_frame_has_the_requested_shape():
    env = make("invertedpendulum", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=SEED)
    try:
        frame = env.render()
    except RuntimeError as error:
        pytest.skip(f"no offscreen OpenGL backend works here: {error.__cause__ or error}")
    finally:
        env.close()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0


def test_names_label_the_quantities_they_name():
    humanoid = make("humanoid")
    humanoid.reset(seed=SEED)
    obs = humanoid.step(_actions(humanoid, 1)[0])[0]
    model, data = humanoid.unwrapped.model, humanoid.unwrapped.data
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    knee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "left_knee")
    assert obs["root_z"] == [data.qpos[2]] and obs["root_quat_w"] == [data.qpos[3]]
    assert obs["root_velocity_x"] == [data.qvel[0]] and obs["root_angular_velocity_x"] == [data.qvel[3]]
    assert obs["left_knee"] == [data.qpos[model.jnt_qposadr[knee]]]
    assert obs["com_inertia_torso_9"] == [pytest.approx(model.body_mass[torso])]
    assert obs["com_inertia_torso_2"] == [data.cinert[torso][2]]
    assert obs["com_velocity_torso_3"] == [data.cvel[torso][3]]
    assert obs["actuator_force_left_knee_angular_velocity"] == [data.qfrc_actuator[model.jnt_dofadr[knee]]]

    standup = make("humanoidstandup")   # lying down: the pelvis touches the floor at once
    standup.reset(seed=SEED)
    obs = standup.step(np.zeros(standup.action_space.shape, np.float32))[0]
    data = standup.unwrapped.data
    pelvis = mujoco.mj_name2id(standup.unwrapped.model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    torque_z, force_z = data.cfrc_ext[pelvis][2], data.cfrc_ext[pelvis][5]
    assert torque_z != force_z
    assert obs["external_contact_force_pelvis_2"] == [torque_z] and obs["external_contact_force_pelvis_5"] == [force_z]

    reacher = make("reacher")
    obs = reacher.reset(seed=SEED)[0]
    raw = reacher.unwrapped
    gap = raw.get_body_com("fingertip") - raw.get_body_com("target")
    assert obs["fingertip_to_target_x"] == [gap[0]] and obs["fingertip_to_target_y"] == [gap[1]]
    assert obs["sin_joint1_angle"] == [np.sin(raw.data.qpos[1])] and obs["target_y"] == [raw.data.qpos[3]]

    pendulum = make("inverteddoublependulum")
    obs = pendulum.reset(seed=SEED)[0]
    qpos = pendulum.unwrapped.data.qpos
    assert obs["cart_x"] == [qpos[0]] and obs["cos_pole2_angle"] == [np.cos(qpos[2])]

    walker = make("walker2d")
    obs = walker.reset(seed=SEED)[0]
    model, qpos = walker.unwrapped.model, walker.unwrapped.data.qpos
    left_thigh = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "thigh_left_joint")
    assert obs["left_thigh_angle"] == [qpos[model.jnt_qposadr[left_thigh]]] and obs["torso_height"] == [qpos[1]]


def test_import_registers_cheaply_and_picks_an_offscreen_backend():
    probe = ("import sys, os, c2c.envs.mujoco; from c2c.envs import spec; spec('ant'); "
             "print('mujoco' in sys.modules, os.environ['MUJOCO_GL'])")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "False" and out[1] in ("egl", "osmesa")


_NAN_QPOS = ("d = env.unwrapped.data; d.qpos[0] = float('nan'); mujoco.mj_checkPos(env.unwrapped.model, d); "
             "print('BADQPOS', d.warning[mujoco.mjtWarning.mjWARN_BADQPOS].number)")


def test_mujoco_never_writes_its_log_into_the_working_folder(tmp_path):
    """MuJoCo appends every warning to MUJOCO_LOG.TXT in the current folder; c2c's envs switch that off."""
    probe = ("import mujoco; from c2c.envs.mujoco import MujocoTask; "
             "env = MujocoTask('humanoid', version='v4'); " + _NAN_QPOS)
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert "BADQPOS 1" in out.stdout and "Nan, Inf or huge value in QPOS" in out.stdout + out.stderr
    assert list(tmp_path.iterdir()) == []
    # the control: the same warning on a model built by mujoco alone does write the file there
    control = tmp_path / "control"
    control.mkdir()
    plain = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/>"
             "<geom size=\"0.1\"/></body></worldbody></mujoco>'); "
             "env = type('E', (), {'unwrapped': type('U', (), {'model': m, 'data': mujoco.MjData(m)})}); "
             + _NAN_QPOS)
    out = subprocess.run([sys.executable, "-c", plain], cwd=control, capture_output=True, text=True, check=True)
    assert "BADQPOS 1" in out.stdout and (control / "MUJOCO_LOG.TXT").is_file()


def test_v4_protocol_names_the_v4_id_and_its_options():
    env = make("ant", version="v4")
    protocol = env.protocol()
    assert (protocol["version"], protocol["gym_id"], protocol["observation_names"]) == ("v4", "Ant-v4", 27)
    assert protocol["v4_options"]["use_contact_forces"] is False and "v5_options" not in protocol
    assert env.v5_options == {} and make("ant").protocol()["v5_options"]["include_cfrc_ext_in_observation"]


def test_a_rendering_env_draws_a_wider_floor_and_steps_the_same():
    """The gait video never runs off the drawn floor; widening it changes no physics."""
    import mujoco
    plain, rendering = make("halfcheetah"), make("halfcheetah", render_mode="rgb_array")
    model = rendering.env.unwrapped.model
    planes = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    assert planes and all(model.geom_size[g][0] >= 1000 for g in planes)
    a, _ = plain.reset(seed=5)
    b, _ = rendering.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(200):
        action = rng.uniform(-1, 1, 6)
        a, ra, *_ = plain.step(action)
        b, rb, *_ = rendering.step(action)
        assert a == b and ra == rb
    assert a["rootx_velocity"][0] != 0.0
