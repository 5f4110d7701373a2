"""The named MuJoCo envs against Gymnasium's raw v5 envs, run side by side."""
from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys

# c2c.envs.mujoco first: it sets MUJOCO_GL, which mujoco reads when first imported.
from c2c.envs.mujoco import TASKS, MujocoTask, actuator_names, observation_names, to_vector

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


def test_values_equal_raw_v5_observation_in_order(pair):
    name, named, raw = pair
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


def test_names_follow_the_joint_types(pair):
    name, named, _ = pair
    model = named.unwrapped.model
    names = set(named.names)
    kinds = mujoco.mjtJoint
    for joint in range(model.njnt):
        joint_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        kind = kinds(int(model.jnt_type[joint]))
        observed = not (name == "reacher" and joint >= 2)   # Reacher-v5 observes qvel[:2] only
        if kind == kinds.mjJNT_SLIDE:
            assert (f"{joint_name}_velocity" in names) == observed
            assert f"{joint_name}_angular_velocity" not in names
        elif kind == kinds.mjJNT_HINGE:
            assert f"{joint_name}_angular_velocity" in names
            assert f"{joint_name}_velocity" not in names
            assert (joint_name in names) != ({f"{joint_name}_sin", f"{joint_name}_cos"} <= names)
        else:
            assert kind == kinds.mjJNT_FREE
            readable = [f"{joint_name}_{part}" for part in
                        ("z", "qw", "qx", "qy", "qz", "x_velocity", "z_velocity",
                         "x_angular_velocity", "z_angular_velocity")]
            assert set(readable) <= names
            # root x and y are excluded from the observation, so from the names
            assert f"{joint_name}_x" not in names and f"{joint_name}_y" not in names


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
    assert not any("inertia" in n or "com_velocity" in n for n in lean.names)


def test_ant_unnamed_bodies_get_geom_names():
    names = observation_names("ant")
    assert "left_ankle_contact_force_z" in names and not any("None" in n for n in names)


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
        options = spec(name).options
        assert {"max_steps", "render_mode", "width", "height", *task.v5_options} == set(options)
        assert ("reset_noise_scale" in options) == ("reset_noise_scale" in signature.parameters)
    quiet = make("invertedpendulum", reset_noise_scale=0.0)
    obs, _ = quiet.reset(seed=SEED)
    assert to_vector(obs).tolist() == [0.0, 0.0, 0.0, 0.0]
    with pytest.raises(TypeError, match="reset_noise_scale"):
        make("reacher", reset_noise_scale=0.1)


def test_action_description_and_protocol_match_the_model(pair):
    name, named, raw = pair
    model = named.unwrapped.model
    description = spec(name).actions[0]
    listed = description.split(": ", 1)[1].split(", ")
    assert listed == actuator_names(model) == list(named.protocol()["actuators"])
    low, high = raw.action_space.low, raw.action_space.high
    assert description.startswith(f"{model.nu} ") and f"[{low[0]:g}, {high[0]:g}]" in description
    protocol = json.loads(json.dumps(named.protocol()))
    assert protocol["v5_id"] == TASKS[name].v5_id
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
    assert obs["root_z"] == [data.qpos[2]] and obs["root_qw"] == [data.qpos[3]]
    assert obs["root_x_velocity"] == [data.qvel[0]] and obs["root_x_angular_velocity"] == [data.qvel[3]]
    assert obs["left_knee"] == [data.qpos[model.jnt_qposadr[knee]]]
    assert obs["torso_mass"] == [pytest.approx(model.body_mass[torso])]
    assert obs["torso_inertia_zz"] == [data.cinert[torso][2]]
    assert obs["torso_com_velocity_x"] == [data.cvel[torso][3]]
    assert obs["left_knee_actuator_force"] == [data.qfrc_actuator[model.jnt_dofadr[knee]]]

    standup = make("humanoidstandup")   # lying down: the pelvis touches the floor at once
    standup.reset(seed=SEED)
    obs = standup.step(np.zeros(standup.action_space.shape, np.float32))[0]
    data = standup.unwrapped.data
    pelvis = mujoco.mj_name2id(standup.unwrapped.model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    torque_z, force_z = data.cfrc_ext[pelvis][2], data.cfrc_ext[pelvis][5]
    assert torque_z != force_z
    assert obs["pelvis_contact_torque_z"] == [torque_z] and obs["pelvis_contact_force_z"] == [force_z]

    reacher = make("reacher")
    obs = reacher.reset(seed=SEED)[0]
    raw = reacher.unwrapped
    gap = raw.get_body_com("fingertip") - raw.get_body_com("target")
    assert obs["fingertip_minus_target_x"] == [gap[0]] and obs["fingertip_minus_target_y"] == [gap[1]]
    assert obs["joint1_sin"] == [np.sin(raw.data.qpos[1])] and obs["target_y"] == [raw.data.qpos[3]]

    pendulum = make("inverteddoublependulum")
    obs = pendulum.reset(seed=SEED)[0]
    qpos = pendulum.unwrapped.data.qpos
    assert obs["slider"] == [qpos[0]] and obs["hinge2_cos"] == [np.cos(qpos[2])]


def test_import_registers_cheaply_and_picks_an_offscreen_backend():
    probe = ("import sys, os, c2c.envs.mujoco; from c2c.envs import spec; spec('ant'); "
             "print('mujoco' in sys.modules, os.environ['MUJOCO_GL'])")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "False" and out[1] in ("egl", "osmesa")
