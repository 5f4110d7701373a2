"""``c2c fit`` (feature maps synthesized and fitted by ARS on a MuJoCo task) and ``c2c eval-fit``
(a stored continuous champion played on seeds): their arguments and what they run (:mod:`c2c.continuous`)."""
from __future__ import annotations

from pathlib import Path

from c2c import ars, parallel, program, prompts
from c2c.continuous import (DEFAULT_MODEL, MAPS, PROMPT, TEST_SEEDS, Config, Synthesis, absent_names_problem,
                            env_version_options, eval_table, evaluate_champion, fit_table, load_champion,
                            make_env, random_transitions)
from c2c.envs.mujoco import VERSIONS as ENV_VERSIONS
from c2c.llm import LLM, PendingAnswer


def add_fit_arguments(p) -> None:
    p.add_argument("task", help="a MuJoCo task, e.g. halfcheetah, invertedpendulum")
    p.add_argument("--maps", type=int, default=MAPS, help=f"feature maps to synthesize (L, default {MAPS})")
    p.add_argument("--budget", type=int, default=ars.ARSConfig().episodes,
                   help=f"ARS episodes per fit (default {ars.ARSConfig().episodes}: "
                        f"{ars.ITERATIONS} iterations of {ars.DIRECTIONS} directions, both signs)")
    p.add_argument("--workers", type=int, default=None, help="rollout workers (default: every local core)")
    p.add_argument("--executor", choices=parallel.EXECUTORS, default="process")
    p.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    p.add_argument("--llm", default=None, help="replay (default, or $C2C_LLM), record, rewrite, live, manual")
    p.add_argument("--model", default=DEFAULT_MODEL)
    from c2c.llm import PROVIDERS
    p.add_argument("--provider", choices=PROVIDERS, default=None,
                   help="the LLM provider, part of every cassette key (default: $C2C_PROVIDER, else anthropic)")
    p.add_argument("--base-url", default=None, metavar="URL",
                   help="where live calls go, e.g. http://127.0.0.1:8000/v1 (default: $C2C_BASE_URL, else the "
                        "provider's API); not part of the key, kept in provenance")
    p.add_argument("--prompt", choices=tuple(prompts.CONTINUOUS_PROMPTS), default=PROMPT,
                   help="the feature-map prompt: 'paper' (default: the paper's information and no more) or "
                        "'informative' (c2c's richer prompt: mission, actuators and bounds, time step, cap, "
                        "how the terms are standardised and clipped)")
    p.add_argument("--shared-sample", action="store_true",
                   help="show every map the same random transitions (the reference code) instead of a fresh "
                        "sample per map (the paper)")
    p.add_argument("--env-version", choices=ENV_VERSIONS, default="v5",
                   help="Gymnasium's v5 ids (default) or v4, the ids the paper ran")
    p.add_argument("--no-baseline", action="store_true", help="skip the raw-observation ARS baseline")
    p.add_argument("--out", default=None, help="run folder (default runs/TASK-continuous)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run_fit_cli(args) -> int:
    import sys

    from c2c.errors import EXIT_PENDING
    config = Config(task=args.task, maps=args.maps, model=args.model, baseline=not args.no_baseline,
                    ars=ars.ARSConfig.for_budget(args.budget), prompt=getattr(args, "prompt", PROMPT),
                    shared_sample=getattr(args, "shared_sample", False),
                    env_options=env_version_options(getattr(args, "env_version", "v5")))
    out = Path(args.out or f"runs/{args.task}-continuous")
    make_env(config.task, config.env_options).close()      # a bad task or option fails before any worker starts
    llm = LLM(args.llm)
    executor = parallel.make_executor(args.executor, args.workers, args.address)
    try:
        record = Synthesis(config, llm, out, executor, progress=not args.quiet).run()
    except PendingAnswer as e:
        print(f"\n{e}", file=sys.stderr)
        return EXIT_PENDING
    finally:
        executor.close()
    print(fit_table(record))
    print(f"run record: {out / 'run.json'}")
    return 0


def add_eval_arguments(p) -> None:
    p.add_argument("champion", help="a stored champion JSON (or a run folder holding champion.json)")
    p.add_argument("--seeds", type=int, nargs="+", default=list(TEST_SEEDS))
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--executor", choices=parallel.EXECUTORS, default="process")
    p.add_argument("--address", default=None)
    p.add_argument("--env-version", choices=ENV_VERSIONS, default=None,
                   help="play on Gymnasium's v5 or v4 ids (default: the version the champion was fitted on)")


def run_eval_cli(args) -> int:
    """Play a stored champion on the seeds; exit 2 for a champion that cannot be played, 1 when
    an episode failed (no median is reported when every one did)."""
    import sys
    champion = load_champion(args.champion, env_version=getattr(args, "env_version", None))
    if champion["source"] is not None:       # no silent zeros: a map fitted on other names is refused
        states = random_transitions(champion["task"], 24, env_options=champion.get("env_options"))
        problem = absent_names_problem(champion["source"], states, champion["terms"])
        if problem:
            print(f"c2c eval-fit: {args.champion}: {problem}", file=sys.stderr)
            return 2
    executor = parallel.make_executor(args.executor, args.workers, args.address)
    try:
        result = evaluate_champion(champion, args.seeds, executor)
    except program.ProgramError as e:
        print(f"c2c eval-fit: {args.champion}: {e}", file=sys.stderr)
        return 2
    finally:
        executor.close()
    print(eval_table(champion, result))
    failed = [e for e in result["errors"] if e]
    if failed:
        print(f"c2c eval-fit: {len(failed)} of {len(result['errors'])} episodes failed; the first: {failed[0]}",
              file=sys.stderr)
        return 1
    return 0
