"""Continuous control: the LLM writes a feature map, Augmented Random Search fits its weights.

The method of the paper's MuJoCo section (reference-facts section 3), in order:

1. ``random_transitions``: drive the task with uniform random actions and keep
   the transitions; every 6th goes into the prompt. As in the paper, each map
   gets a fresh sample (``sample_seeds``: map i uses env seed
   ``random_env_seed + i`` and action seed ``random_action_seed + i``);
   ``shared_sample`` gives the reference code's single sample for all maps.
   The prompt (``build_prompt``) is the paper's information and no more
   (``prompt="paper"``, reference-facts 3c) or c2c's richer first prompt
   (``prompt="informative"``).
2. ``synthesize``: ask for L independent feature maps ``terms(state, t)`` of m
   terms (map i's prompt, sample index i). A map that fails to load, reads a
   name the observation does not have, or does not return m finite floats on
   its own sample's states, is kept with its error and skipped.
3. ``fit_map``: fit ``W`` of ``a = clip(W @ normalize(phi(o, t)), low, high)``
   by ARS (:mod:`c2c.ars`), its rollouts played through :mod:`c2c.parallel`.
4. select the map whose fit scores best on the VALIDATION seeds, refit it with
   fresh ARS seeds, and report the median refit on the held-out TEST seeds.
   (The reference selected on its test seeds; c2c does not.)
5. the baseline a user would pick instead: the same ARS on the raw normalized
   observation (Mania et al.), same budget and seeds.

Every constant of the protocol is a :class:`Config` field (ARS's in
:class:`c2c.ars.ARSConfig`) and lands in the run record.

One job per module, every name re-exported here (``continuous.X``):

- :mod:`c2c.continuous.config`: the protocol's constants, :class:`Config`, ``make_env``;
- :mod:`c2c.continuous.prompt`: step 1, the random transitions, each map's sample and its prompt;
- :mod:`c2c.continuous.checks`: step 2, checking a map the model wrote on its sample's states;
- :mod:`c2c.continuous.fitting`: step 3, episodes in contained children (in workers), ARS fits, evaluation;
- :mod:`c2c.continuous.champion`: stored champions: writing, loading, checking, playing again;
- :mod:`c2c.continuous.run`: steps 4 and 5, the run (:class:`Synthesis`) and its record.

The ``c2c fit`` and ``c2c eval-fit`` commands are in :mod:`c2c.cli.continuous`.
"""
from c2c.continuous.champion import (CHAMPION_FORMAT, champion_dict, champion_problem, eval_table,
                                     evaluate_champion, load_champion, program_error)
from c2c.continuous.checks import ABSENT_KEPT, absent_names_error, absent_names_problem, check_map, map_from_reply
from c2c.continuous.config import (DECIMALS, DEFAULT_MODEL, FIT_SEED, FULL_STATE_MAX, MAPS, MAX_TOKENS, MISSION,
                                   PROMPT, RANDOM_ACTION_SEED, RANDOM_ENV_SEED, RANDOM_STEPS, RAW, REFIT_SEEDS,
                                   ROLLOUT_TIME_S, SHOWN_EVERY, TERMS, TEST_SEEDS, VALIDATE_TIME_S, VALIDATION_SEEDS,
                                   Config, env_version_options, make_env)
from c2c.continuous.fitting import Player, evaluate, feature_count, fit_map, play
from c2c.continuous.prompt import (BLOCKS, block_pattern, build_prompt, map_samples, random_transitions, sample_seeds,
                                   shown_names, transition_lines)
from c2c.continuous.run import PendingMaps, Synthesis, finished_fit, fit_table

__all__ = [
    # config
    "DEFAULT_MODEL", "MAPS", "TERMS", "MAX_TOKENS", "RANDOM_STEPS", "RANDOM_ENV_SEED", "RANDOM_ACTION_SEED",
    "SHOWN_EVERY", "DECIMALS", "FULL_STATE_MAX", "PROMPT", "VALIDATION_SEEDS", "TEST_SEEDS", "FIT_SEED",
    "REFIT_SEEDS", "ROLLOUT_TIME_S", "VALIDATE_TIME_S", "MISSION", "RAW", "Config", "make_env",
    "env_version_options",
    # prompt
    "BLOCKS", "random_transitions", "sample_seeds", "map_samples", "shown_names", "block_pattern",
    "transition_lines", "build_prompt",
    # checks
    "ABSENT_KEPT", "absent_names_error", "check_map", "absent_names_problem", "map_from_reply",
    # fitting
    "play", "Player", "feature_count", "fit_map", "evaluate",
    # champion
    "CHAMPION_FORMAT", "champion_dict", "load_champion", "champion_problem", "evaluate_champion", "program_error",
    "eval_table",
    # run
    "finished_fit", "Synthesis", "PendingMaps", "fit_table",
]
