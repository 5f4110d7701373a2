"""The protocol of a continuous run: its constants, :class:`Config`, and the MuJoCo task it runs on
(``make_env``; ``env_version_options`` the env options of a Gymnasium version).

Every constant of the protocol is a :class:`Config` field (ARS's in
:class:`c2c.ars.ARSConfig`) and lands in the run record.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from c2c import ars, prompts

DEFAULT_MODEL = "claude-opus-4-8"        # the paper's model for MuJoCo
MAPS = 6                                 # L: independent feature maps per task
TERMS = 14                               # m: terms per map
MAX_TOKENS = 4000
RANDOM_STEPS = 240
RANDOM_ENV_SEED = 900
RANDOM_ACTION_SEED = 0
SHOWN_EVERY = 6                          # 240 / 6 = 40 transitions in the prompt
DECIMALS = 4
FULL_STATE_MAX = 60                      # wider observations show only joint positions and velocities
PROMPT = "paper"                         # the default prompt (prompts.CONTINUOUS_PROMPTS)
VALIDATION_SEEDS = tuple(range(3000, 3010))
TEST_SEEDS = tuple(range(4000, 4010))
FIT_SEED = 0                             # ARS direction seed of each map's first fit
REFIT_SEEDS = (1, 2, 3)                  # the selected map's refits (and the baseline's fits)
ROLLOUT_TIME_S = 60.0                    # one episode; beyond it the rollout fails with TimeUp
VALIDATE_TIME_S = 20.0                   # loading a map and running it on the recorded states
MISSION = "Earn the highest episode return you can."
RAW = None                               # the feature "map" of the baseline: the raw observation


@dataclass
class Config:
    """Everything that decides a continuous run; stored in the run record as its protocol."""

    task: str
    maps: int = MAPS
    terms: int = TERMS
    model: str = DEFAULT_MODEL
    max_tokens: int = MAX_TOKENS
    random_steps: int = RANDOM_STEPS
    random_env_seed: int = RANDOM_ENV_SEED
    random_action_seed: int = RANDOM_ACTION_SEED
    shown_every: int = SHOWN_EVERY
    decimals: int = DECIMALS
    full_state_max: int = FULL_STATE_MAX
    prompt: str = PROMPT                 # "paper" or "informative" (prompts.CONTINUOUS_PROMPTS)
    shared_sample: bool = False          # True: one sample of random transitions for every map
    validation_seeds: tuple[int, ...] = VALIDATION_SEEDS
    test_seeds: tuple[int, ...] = TEST_SEEDS
    fit_seed: int = FIT_SEED
    refit_seeds: tuple[int, ...] = REFIT_SEEDS
    baseline: bool = True
    rollout_time_s: float = ROLLOUT_TIME_S
    ars: ars.ARSConfig = field(default_factory=ars.ARSConfig)
    env_options: dict = field(default_factory=dict)

    def __post_init__(self):
        from c2c.errors import BadValue, require_int
        if self.prompt not in prompts.CONTINUOUS_PROMPTS:
            raise BadValue(f"prompt must be one of {', '.join(prompts.CONTINUOUS_PROMPTS)}, got {self.prompt!r}")
        for name in ("maps", "terms", "max_tokens"):
            require_int(name, getattr(self, name), 1)
        seeds = [self.random_env_seed, self.random_action_seed, self.fit_seed, *self.validation_seeds,
                 *self.test_seeds, *self.refit_seeds]
        if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
            raise BadValue(f"seeds must be integers >= 0; got {seeds}")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["ars"] = self.ars.to_dict()
        for k in ("validation_seeds", "test_seeds", "refit_seeds"):
            d[k] = list(d[k])
        return d

    # What a run recorded before a field existed did: the informative prompt, one shared sample.
    LEGACY = {"prompt": prompts.LEGACY_CONTINUOUS_PROMPT, "shared_sample": True}

    @classmethod
    def from_protocol(cls, protocol: dict) -> "Config":
        """The Config of a recorded run (its protocol), old runs included (see ``LEGACY``)."""
        fields = {f.name for f in dataclasses.fields(cls)}
        kw = {**cls.LEGACY, **{k: v for k, v in protocol.items() if k in fields}}
        if isinstance(kw.get("ars"), dict):
            kw["ars"] = ars.ARSConfig.from_dict(kw["ars"])
        for k in ("validation_seeds", "test_seeds", "refit_seeds"):
            if k in kw:
                kw[k] = tuple(kw[k])
        return cls(**kw)


def make_env(task: str, env_options: dict | None = None):
    """The MuJoCo task ``task`` with ``env_options``; bad names and options raise :class:`c2c.errors.C2CError`."""
    from c2c.envs import spec
    from c2c.envs.mujoco import MujocoTask
    from c2c.errors import BadOption, BadValue, UnknownName
    if spec(task).family != "mujoco":
        raise UnknownName(f"{task!r} is not a MuJoCo task; `c2c envs --family mujoco` lists them")
    try:
        return MujocoTask(task, **(env_options or {}))    # its own messages name the version's options
    except TypeError as e:
        raise BadOption(str(e)) from e
    except ValueError as e:
        raise BadValue(str(e)) from e


def env_version_options(version: str | None) -> dict:
    """The env options that select ``version`` (v5, the default, adds none: old protocols stay as they were)."""
    return {} if version in (None, "v5") else {"version": version}
