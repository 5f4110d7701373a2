"""Step 1 of a continuous run: the random transitions each map is shown, and its prompt.

``random_transitions`` drives the task with uniform random actions; each map
gets its own sample (``sample_seeds``, ``map_samples``); ``shown_names`` and
``transition_lines`` choose what of it the prompt shows, and ``build_prompt``
writes the prompt in the style ``Config.prompt`` names: the paper's
information and no more (``"paper"``), or c2c's richer first prompt
(``"informative"``), kept byte for byte (prompts are part of cassette keys).
"""
from __future__ import annotations

import json
from typing import Sequence

import numpy as np

from c2c import prompts
from c2c.continuous.config import (DECIMALS, FULL_STATE_MAX, MISSION, RANDOM_ACTION_SEED, RANDOM_ENV_SEED,
                                   RANDOM_STEPS, SHOWN_EVERY, Config, make_env)
from c2c.envs.mujoco import ACTUATOR_FORCE, BODY_BLOCKS

# Observation blocks left out of the transition lines for wide observations: name prefix -> title
# (the informative prompt shows the titles). Body blocks are <prefix>_<body>_<i>, the actuator
# forces <prefix>_<velocity name>.
BLOCKS = {"com_inertia": "inertia (cinert)", "com_velocity": "centre-of-mass velocity (cvel)",
          "external_contact_force": "external contact force (cfrc_ext)",
          ACTUATOR_FORCE: "actuator force (qfrc_actuator)"}


def random_transitions(task: str, steps: int = RANDOM_STEPS, env_seed: int = RANDOM_ENV_SEED,
                       action_seed: int = RANDOM_ACTION_SEED, env_options: dict | None = None) -> list[dict]:
    """``steps`` transitions under uniform random actions; an ended episode resets (unseeded)."""
    env = make_env(task, env_options)
    rng = np.random.default_rng(action_seed)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    state, _ = env.reset(seed=env_seed)
    t, out = 0, []
    for _ in range(steps):
        action = rng.uniform(low, high)
        after, reward, terminated, truncated, _ = env.step(action)
        out.append({"t": t, "state": state, "action": action.tolist(), "next": after, "reward": reward})
        state, t = after, t + 1
        if terminated or truncated:
            state, _ = env.reset()
            t = 0
    env.close()
    return out


def sample_seeds(config: Config, index: int) -> tuple[int, int]:
    """(env seed, action seed) of map ``index``'s sample of random transitions.

    A fresh sample per map, as in the paper: the configured seeds plus the map index
    (``random_env_seed + index``, ``random_action_seed + index``), so map 0 sees the sample a
    shared run would. With ``shared_sample`` (the reference code, and every run recorded before
    the option existed) every map gets the configured seeds.
    """
    if config.shared_sample:
        return config.random_env_seed, config.random_action_seed
    return config.random_env_seed + index, config.random_action_seed + index


def map_samples(config: Config) -> list[dict]:
    """Per map: its seeds, its random transitions and its prompt.

    A sample (and its prompt) is drawn once per distinct pair of seeds; ``env_steps`` counts
    the steps of a sample at its first use only.
    """
    drawn: dict[tuple[int, int], tuple[list[dict], str]] = {}
    out = []
    for index in range(config.maps):
        seeds = sample_seeds(config, index)
        fresh = seeds not in drawn
        if fresh:
            transitions = random_transitions(config.task, config.random_steps, *seeds,
                                             env_options=config.env_options)
            drawn[seeds] = (transitions, build_prompt(config.task, transitions, config))
        transitions, prompt = drawn[seeds]
        out.append({"map": index, "env_seed": seeds[0], "action_seed": seeds[1], "transitions": transitions,
                    "prompt": prompt, "env_steps": len(transitions) if fresh else 0})
    return out


def _block_of(name: str) -> str | None:
    return next((prefix for prefix in BLOCKS if name.startswith(prefix + "_")), None)


def shown_names(names: Sequence[str], full_state_max: int = FULL_STATE_MAX) -> tuple[list[str], dict]:
    """The names shown in transition lines, and the omitted blocks (prefix -> names).

    Observations wider than ``full_state_max`` (Ant's contact forces, the humanoids' 348) keep
    their joint positions and velocities in the transition lines and leave out the blocks of
    ``BLOCKS``: at 40 lines of two states each, every name of a humanoid state would make the
    prompt several hundred thousand characters long. The prompt then names what it left out
    (``block_pattern``).
    """
    if len(names) <= full_state_max:
        return list(names), {}
    omitted: dict[str, list[str]] = {}
    kept = []
    for name in names:
        block = _block_of(name)
        if block is None:
            kept.append(name)
        else:
            omitted.setdefault(block, []).append(name)
    return kept, omitted


def block_pattern(prefix: str, names: Sequence[str]) -> str:
    """The names of an omitted block in one phrase, e.g. ``com_velocity_<body>_<i> for i in 0..5 and
    <body> in torso, lwaist``; expanding it gives ``names`` again, in order."""
    rest = [name[len(prefix) + 1:] for name in names]
    if prefix in BODY_BLOCKS:
        bodies = list(dict.fromkeys(r.rsplit("_", 1)[0] for r in rest))
        return f"{prefix}_<body>_<i> for i in 0..{BODY_BLOCKS[prefix] - 1} and <body> in {', '.join(bodies)}"
    return f"{prefix}_<name> for <name> in {', '.join(rest)}"


def _rounded(values: dict | list, keep: Sequence[str] | None, decimals: int, as_list: bool = False):
    if isinstance(values, dict):
        names = keep if keep is not None else list(values)
        if as_list:
            return [round(float(values[k][0]), decimals) for k in names]
        return {k: round(float(values[k][0]), decimals) for k in names}
    return [round(float(v), decimals) for v in values]


def transition_lines(transitions: list[dict], keep: Sequence[str], every: int = SHOWN_EVERY,
                     decimals: int = DECIMALS, as_list: bool = False) -> list[str]:
    """Every ``every``-th transition as a JSON line {state, action, next, reward}.

    ``as_list`` writes states as lists in the order of ``keep`` (for wide observations,
    where repeating every name on every line would dominate the prompt).
    """
    return [json.dumps({"state": _rounded(tr["state"], keep, decimals, as_list),
                        "action": _rounded(tr["action"], None, decimals),
                        "next": _rounded(tr["next"], keep, decimals, as_list),
                        "reward": round(float(tr["reward"]), decimals)})
            for tr in transitions[::every]]


def _omitted_text(omitted: dict, total: int, kept: int) -> str:
    if not omitted:
        return ""
    lines = [f"- the observation is wide: the names above and the transition lines below cover only its {kept} "
             f"joint positions and velocities; its other {total - kept} values are in state too, but left out "
             "here to keep this prompt short. They are these blocks:"]
    for prefix, names in omitted.items():
        lines.append(f"  {BLOCKS[prefix]}: {block_pattern(prefix, names)}")
    return "\n".join(lines) + "\n"


def _abridged_text(omitted: dict, total: int, kept: int) -> str:
    """The paper prompt's one note for wide observations: which names the lines leave out."""
    if not omitted:
        return ""
    return (f"To keep this prompt short, the states below show {kept} of their {total} fields. Every state also "
            f"holds the other {total - kept}, named:\n"
            + "".join(f"- {block_pattern(prefix, names)}\n" for prefix, names in omitted.items()))


def build_prompt(task: str, transitions: list[dict], config: Config | None = None) -> str:
    """The feature-map prompt for ``transitions`` in the style ``config.prompt`` names."""
    c = config or Config(task)
    if c.prompt == "paper":
        return _paper_prompt(transitions, c)
    return _informative_prompt(task, transitions, c)


def _paper_prompt(transitions: list[dict], c: Config) -> str:
    """The paper's information and no more (reference-facts 3c): no mission, actuators, bounds,
    time step, episode cap, normalizer or clipping; the names reach the model as the keys of the
    transitions' JSON states."""
    names = list(transitions[0]["state"])
    kept, omitted = shown_names(names, c.full_state_max)
    lines = transition_lines(transitions, kept, c.shown_every, c.decimals)
    fill = {"__M__": str(c.terms), "__FIRST__": names[0], "__DECIMALS__": str(c.decimals),
            "__ABRIDGED__": _abridged_text(omitted, len(names), len(kept)), "__TRANSITIONS__": "\n".join(lines)}
    text = prompts.template(prompts.CONTINUOUS_PROMPTS["paper"])
    for k, v in fill.items():
        text = text.replace(k, v)
    return text


def _informative_prompt(task: str, transitions: list[dict], c: Config) -> str:
    """c2c's first prompt, kept byte for byte: recorded runs replay their cassettes through it."""
    env = make_env(task, c.env_options)
    names = list(env.names)
    proto = env.protocol()
    low, high = env.action_space.low, env.action_space.high
    env.close()
    kept, omitted = shown_names(names, c.full_state_max)
    bounds = sorted({(float(a), float(b)) for a, b in zip(low, high)})
    bounds_text = ", ".join(f"[{a:g}, {b:g}]" for a, b in bounds)
    actions = (f"a list of {len(proto['actuators'])} floats in {bounds_text}, one per actuator, in order: "
               f"{', '.join(proto['actuators'])}")
    lines = transition_lines(transitions, kept, c.shown_every, c.decimals, as_list=bool(omitted))
    fill = {
        "__M__": str(c.terms), "__MISSION__": MISSION, "__COUNT__": str(len(names)), "__FIRST__": names[0],
        "__NAMES__": ", ".join(kept), "__OMITTED__": _omitted_text(omitted, len(names), len(kept)),
        "__ACTIONS__": actions, "__CAP__": str(proto["max_steps"]), "__DT__": f"{proto['dt']:g}",
        "__SHOWN_NOTE__": (f" ({len(lines)} of {len(transitions)}, every {c.shown_every}th; an episode that "
                           "ended was reset)" + ("; each state is a list of the values of the names above, "
                                                 "in their order" if omitted else "")),
        "__TRANSITIONS__": "\n".join(lines),
    }
    text = prompts.template(prompts.CONTINUOUS_PROMPTS["informative"])
    for k, v in fill.items():
        text = text.replace(k, v)
    return text
