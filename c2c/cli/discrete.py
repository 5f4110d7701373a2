"""The discrete commands: ``c2c synthesize``, ``replay``, ``demo`` and ``eval`` (a program on an env)."""
from __future__ import annotations

import sys
from pathlib import Path

DEMO_RUN = "runs/pong"             # in the fixtures folder (c2c.paths.fixtures)
PAPER_PONG = "paper: Pong +18 after 7 calls, 27k tokens, 25,312 env steps before the champion"


def _run_loop(config, llm, out, progress=True):
    """Run the revision loop; a cassette miss propagates (exit 3), a pending manual answer exits 75."""
    from c2c.discrete import Revision
    from c2c.errors import EXIT_PENDING
    from c2c.llm import PendingAnswer
    from c2c.memo import Memo
    try:
        return Revision(config, llm, out, memo=Memo(), progress=progress).run(), 0
    except PendingAnswer as e:
        print(f"\n{e}", file=sys.stderr)
        return None, EXIT_PENDING


def cmd_synthesize(args) -> int:
    from c2c.discrete import Config, episode_table
    from c2c.llm import LLM
    from c2c.errors import json_dict
    options = json_dict(args.env_options, "--env-options")
    if args.conventions:
        options["conventions"] = args.conventions
    config = Config(game=args.game, episodes=args.episodes, model=args.model, seed=args.seed, env_options=options,
                    sample=args.sample)
    out = Path(args.out or f"runs/{args.game}-s{args.seed}" + (f"-r{args.sample}" if args.sample else ""))
    record, rc = _run_loop(config, LLM(args.llm, provider=args.provider, base_url=args.base_url), out)
    if record is not None:
        print(episode_table(record))
        print(f"run record: {out / 'run.json'}")
    return rc


def cmd_replay(args) -> int:
    from c2c.discrete import episode_table, replay_run
    recorded, fresh, diff = replay_run(Path(args.run), progress=not args.quiet)
    print(episode_table(fresh))
    if diff:
        print(f"c2c replay: MISMATCH: {diff}", file=sys.stderr)
        return 1
    print(f"replay ok: all {len(fresh.episodes)} episodes reproduce their recorded score and length")
    return 0


def cmd_demo(args) -> int:
    from c2c.paths import fixtures
    path = fixtures() / DEMO_RUN
    if not (path / "run.json").is_file():
        print(f"c2c demo: the recorded run {path} is missing from this checkout", file=sys.stderr)
        return 1
    print(f"Replaying the recorded Pong run {path} offline from its cassettes (no API key, no network).\n"
          "Its cassettes were recorded through c2c's manual backend, not from the API.")
    from c2c.discrete import episode_table, replay_run
    recorded, fresh, diff = replay_run(path, progress=not args.quiet)
    print(episode_table(fresh))
    print(PAPER_PONG)
    champion = fresh.programs[fresh["champion"]["program"]]["source"]
    print("\nchampion program:\n" + champion)
    if diff:
        print(f"c2c demo: the replay does not match the recording: {diff}", file=sys.stderr)
        return 1
    return 0


def cmd_eval(args) -> int:
    from c2c import sandbox
    from c2c.discrete import episode_cap
    from c2c.envs import make
    from c2c.program import ProgramError, extract_code
    from c2c.prompts import facts
    from c2c.rollout import play_contained
    from c2c.errors import BadValue, read_text
    path = Path(args.program)
    if any(seed < 0 for seed in args.seeds):
        raise BadValue(f"--seeds must be integers >= 0, not {args.seeds}")
    if (path / "run.json").is_file() or path.suffix == ".json":
        from c2c.runs import RunRecord
        rec = RunRecord.load(path)
        if not rec["champion"]:
            raise BadValue(f"{rec.path} has no champion yet (no episode finished); evaluate a program file instead")
        source = rec.programs[rec["champion"]["program"]]["source"]
    else:
        source = read_text(path, "program file")
    try:
        source = extract_code(source)
        sandbox.trial(source)
    except ProgramError as e:
        print(f"c2c eval: {path}: {e}", file=sys.stderr)
        return 2
    options = {"variant": args.variant} if args.variant else {}
    if args.conventions:
        options["conventions"] = args.conventions
    env = make(args.env, **options)
    limits = (sandbox.Limits(time_s=args.time_limit) if args.time_limit else sandbox.Limits.for_cap(episode_cap(env)))
    fallback = facts(args.env).fallback
    print(f"{'seed':>6} {'score':>8} {'ticks':>7} {'fallbacks':>9}  end")
    for seed in args.seeds:
        ep = play_contained(source, lambda: env, seed=seed, fallback=fallback, limits=limits)
        end = (ep.stopped or {}).get("message") or ("cap" if ep.truncated else "won" if ep.won else
                                                     "lost" if ep.lost else "ended")
        print(f"{seed:>6} {ep.score!s:>8} {ep.ticks!s:>7} {ep.fallbacks!s:>9}  {end}")
    return 0
