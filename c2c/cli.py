"""The ``c2c`` command. Each subcommand is a thin layer over the library."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_PENDING = 75          # manual mode stopped at a prompt waiting for an answer
DEMO_RUN = "fixtures/runs/pong"
PAPER_PONG = "paper: Pong +18 after 7 calls, 27k tokens, 25,312 env steps before the champion"


def _store(args):
    from c2c.llm import CassetteStore
    return CassetteStore(args.cassettes)


def cmd_llm_pending(args) -> int:
    store = _store(args)
    keys = store.pending_keys()
    if not keys:
        print(f"no prompts are waiting for a manual answer in {store.pending_dir}")
        return 0
    for key in keys:
        req = store.pending_request(key)
        print(f"{key}  model={req.model} sample={req.sample} chars={len(req.prompt_text())}  "
              f"prompt: {store.prompt_path(key)}")
    print(f"\nanswer one with:  c2c llm answer KEY REPLY.txt")
    return 0


def cmd_llm_answer(args) -> int:
    from c2c.llm import answer_pending
    store = _store(args)
    pending = store.pending_keys()
    hits = [k for k in pending if k == args.key or k.startswith(args.key)]
    if len(hits) != 1:
        why = "no prompt is pending under that key" if not hits else f"the prefix matches {len(hits)} pending prompts"
        print(f"c2c llm answer: refused: {why} ({args.key}). `c2c llm pending` lists the waiting prompts.",
              file=sys.stderr)
        return 2
    path = Path(args.file)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        print(f"c2c llm answer: cannot read {path}: {e}", file=sys.stderr)
        return 2
    if not text.strip():
        print(f"c2c llm answer: refused: {path} is empty", file=sys.stderr)
        return 2
    cassette = answer_pending(store, hits[0], text, model=args.model)
    print(f"stored {cassette.key} ({len(text)} chars, provenance manual) in {store.path(cassette.key)}")
    return 0


def cmd_llm_show(args) -> int:
    store = _store(args)
    try:
        key = store.resolve(args.key)
    except KeyError as e:
        print(f"c2c llm show: {e.args[0]}", file=sys.stderr)
        return 2
    if key in store:
        c = store.load(key)
        print(f"key: {c.key}\nprovenance: {json.dumps(c.provenance)}\nmodel asked: {c.request.model}  "
              f"sample: {c.request.sample}  max_tokens: {c.request.max_tokens}")
        print(f"response: stop_reason={c.response.stop_reason} truncated={c.response.truncated} "
              f"usage={c.response.usage} model={c.response.model}")
        print("\n===== prompt =====\n" + c.request.prompt_text())
        print("\n===== reply =====\n" + c.response.text)
    else:
        req = store.pending_request(key)
        print(f"key: {key} (pending: waiting for a manual answer)\n\n===== prompt =====\n{req.prompt_text()}")
    return 0


def cmd_llm_verify(args) -> int:
    store = _store(args)
    problems = store.verify()
    n = len(store.keys())
    if problems:
        for p in problems:
            print(f"BAD  {p}", file=sys.stderr)
        print(f"{len(problems)} problem(s) in {n} cassette(s) in {store.root}", file=sys.stderr)
        return 1
    sources: dict[str, int] = {}
    for c in store:
        sources[c.provenance.get("source", "?")] = sources.get(c.provenance.get("source", "?"), 0) + 1
    detail = ", ".join(f"{v} {k}" for k, v in sorted(sources.items())) or "none recorded yet"
    print(f"ok: {n} cassette(s) in {store.root} parse, match their keys and hold no credential ({detail})")
    return 0


def cmd_cache_clear(args) -> int:
    from c2c.memo import Memo
    memo = Memo(args.dir)
    n = memo.clear()
    print(f"cleared {n} memo entr{'y' if n == 1 else 'ies'} from {memo.directory}")
    return 0


def cmd_envs(args) -> int:
    from c2c.envs import specs
    for s in specs():
        if args.family and s.family != args.family:
            continue
        print(f"{s.name}  [{s.family}]  {s.summary}")
        print(f"    actions: {', '.join(s.actions)}")
        if s.variants:
            print(f"    variants: {', '.join(s.variants)}")
        for opt, meaning in s.options.items():
            print(f"    --{opt}: {meaning}")
    return 0


def _repo_path(rel: str) -> Path:
    here = Path(rel)
    if here.exists():
        return here
    return Path(__file__).resolve().parents[1] / rel


def _run_loop(config, llm, out, progress=True):
    from c2c.discrete import Revision
    from c2c.llm import CassetteMiss, PendingAnswer
    from c2c.memo import Memo
    try:
        return Revision(config, llm, out, memo=Memo(), progress=progress).run(), 0
    except PendingAnswer as e:
        print(f"\n{e}", file=sys.stderr)
        return None, EXIT_PENDING
    except CassetteMiss as e:
        print(f"\n{e}", file=sys.stderr)
        return None, 2


def cmd_synthesize(args) -> int:
    from c2c.discrete import Config
    from c2c.llm import LLM
    options = json.loads(args.env_options) if args.env_options else {}
    config = Config(game=args.game, episodes=args.episodes, model=args.model, seed=args.seed, env_options=options)
    out = Path(args.out or f"runs/{args.game}-s{args.seed}")
    record, rc = _run_loop(config, LLM(args.llm), out)
    if record is not None:
        print(episode_table(record))
        print(f"run record: {out / 'run.json'}")
    return rc


def episode_table(record) -> str:
    lines = [f"{'ep':>3} {'score':>7} {'ticks':>7} {'fallbacks':>9}  reply", "-" * 44]
    for i, ep in enumerate(record.episodes, 1):
        mark = "  * champion" if record["champion"] and record["champion"]["episode"] == i - 1 else ""
        reply = "failed" if ep["reply_failure"] else "ok"
        lines.append(f"{i:>3} {ep['score']!s:>7} {ep['ticks']!s:>7} {ep['fallbacks']!s:>9}  {reply}{mark}")
    ch, t = record["champion"], record.totals
    if ch:
        lines.append(f"champion: episode {ch['episode'] + 1}, score {ch['score']}, {ch['ticks']} ticks, "
                     f"found after {ch['calls']} calls and {ch['env_steps_before']:,} env steps")
    est = " (estimated: manual cassettes)" if t["tokens_estimated"] else ""
    lines.append(f"totals: {t['calls']} calls, {t['input_tokens'] + t['output_tokens']:,} tokens{est}, "
                 f"{t['env_steps']:,} env steps")
    return "\n".join(lines)


def replay_run(path: Path, progress: bool = True) -> tuple[object, object, str | None]:
    """Re-run a recorded run from its cassettes (no memo) and compare it episode by episode."""
    import tempfile
    from c2c.discrete import Config, Revision
    from c2c.llm import LLM
    from c2c.runs import RunRecord
    recorded = RunRecord.load(path)
    p = recorded["protocol"]
    config = Config(**{k: p[k] for k in Config.__dataclass_fields__ if k in p})
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Revision(config, LLM("replay"), tmp, memo=None, progress=progress).run()
    for i, (a, b) in enumerate(zip(recorded.episodes, fresh.episodes), 1):
        for key in ("score", "ticks", "fallbacks", "program"):
            if a[key] != b[key]:
                return recorded, fresh, f"episode {i}: recorded {key} {a[key]!r}, replayed {b[key]!r}"
    if len(recorded.episodes) != len(fresh.episodes):
        return recorded, fresh, f"recorded {len(recorded.episodes)} episodes, replayed {len(fresh.episodes)}"
    return recorded, fresh, None


def cmd_replay(args) -> int:
    from c2c.llm import CassetteMiss
    try:
        recorded, fresh, diff = replay_run(Path(args.run), progress=not args.quiet)
    except CassetteMiss as e:
        print(f"c2c replay: {e}", file=sys.stderr)
        return 1
    print(episode_table(fresh))
    if diff:
        print(f"c2c replay: MISMATCH: {diff}", file=sys.stderr)
        return 1
    print(f"replay ok: all {len(fresh.episodes)} episodes reproduce their recorded score and length")
    return 0


def cmd_demo(args) -> int:
    from c2c.llm import CassetteMiss
    path = _repo_path(DEMO_RUN)
    if not (path / "run.json").is_file():
        print(f"c2c demo: the recorded run {path} is missing from this checkout", file=sys.stderr)
        return 1
    print(f"Replaying the recorded Pong run {path} offline from its cassettes (no API key, no network).\n"
          "Its cassettes were recorded through c2c's manual backend, not from the API.")
    try:
        recorded, fresh, diff = replay_run(path, progress=not args.quiet)
    except CassetteMiss as e:
        print(f"c2c demo: {e}", file=sys.stderr)
        return 1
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
    path = Path(args.program)
    if (path / "run.json").is_file() or path.suffix == ".json":
        from c2c.runs import RunRecord
        rec = RunRecord.load(path)
        source = rec.programs[rec["champion"]["program"]]["source"]
    else:
        source = path.read_text(encoding="utf-8")
    try:
        source = extract_code(source)
        sandbox.load_contained(source)
    except ProgramError as e:
        print(f"c2c eval: {path}: {e}", file=sys.stderr)
        return 2
    options = {"variant": args.variant} if args.variant else {}
    env = make(args.env, **options)
    cap = episode_cap(env) or 20000
    limits = sandbox.Limits(time_s=30 + 0.005 * cap)
    fallback = facts(args.env).fallback
    print(f"{'seed':>6} {'score':>8} {'ticks':>7} {'fallbacks':>9}  end")
    for seed in args.seeds:
        ep = play_contained(source, lambda: env, seed=seed, fallback=fallback, limits=limits)
        end = (ep["stopped"] or {}).get("message") or ("cap" if ep["truncated"] else "won" if ep["won"] else
                                                        "lost" if ep["lost"] else "ended")
        print(f"{seed:>6} {ep['score']!s:>8} {ep['ticks']!s:>7} {ep['fallbacks']!s:>9}  {end}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="c2c", description="Code to Control: LLM-written controllers that run as policies.",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True, help="one of the commands below")
    helps: dict[str, str] = {}

    def command(name: str, help: str, **kw) -> argparse.ArgumentParser:
        helps[name] = help
        return sub.add_parser(name, description=help, **kw)

    llm = command("llm", "the LLM record/replay cache: pending, answer, show, verify")
    llm.add_argument("--cassettes", default=None, help="cassette folder (default: $C2C_CASSETTES or ./cassettes)")
    lsub = llm.add_subparsers(dest="llm_command", metavar="ACTION", required=True)
    lsub.add_parser("pending", help="prompts waiting for a manual answer").set_defaults(func=cmd_llm_pending)
    a = lsub.add_parser("answer", help="store FILE's text verbatim as the reply to a pending prompt")
    a.add_argument("key")
    a.add_argument("file")
    a.add_argument("--model", default=None, help="who answered, if known (stored as the response model)")
    a.set_defaults(func=cmd_llm_answer)
    s = lsub.add_parser("show", help="show a cassette or pending prompt by key or unique prefix")
    s.add_argument("key")
    s.set_defaults(func=cmd_llm_show)
    lsub.add_parser("verify", help="check every cassette parses, matches its key, holds no credential"
                    ).set_defaults(func=cmd_llm_verify)

    cache = command("cache", "the local rollout memo: clear")
    csub = cache.add_subparsers(dest="cache_command", metavar="ACTION", required=True)
    c = csub.add_parser("clear", help="delete every memo entry")
    c.add_argument("--dir", default=None, help="memo folder (default: $C2C_MEMO_DIR or ~/.cache/c2c/memo)")
    c.set_defaults(func=cmd_cache_clear)

    e = command("envs", "list every environment, its actions, options and variants")
    e.add_argument("--family", choices=("flappy", "atari", "mujoco"), default=None)
    e.set_defaults(func=cmd_envs)

    sy = command("synthesize", "run the discrete revision loop on a game (writes a run record)")
    sy.add_argument("game")
    sy.add_argument("--episodes", type=int, default=20)
    sy.add_argument("--llm", default=None, help="replay (default, or $C2C_LLM), record, rewrite, live, manual")
    sy.add_argument("--model", default="claude-haiku-4-5")
    sy.add_argument("--seed", type=int, default=42)
    sy.add_argument("--out", default=None, help="run folder (default runs/GAME-sSEED)")
    sy.add_argument("--env-options", default=None, help="JSON dict of env options, e.g. '{\"variant\": \"heavy\"}'")
    sy.set_defaults(func=cmd_synthesize)
    rp = command("replay", "re-run a recorded run from its cassettes; check every episode reproduces")
    rp.add_argument("run", help="a run folder or its run.json")
    rp.add_argument("--quiet", action="store_true")
    rp.set_defaults(func=cmd_replay)
    ev = command("eval", "evaluate a program (a .py file or a run's champion) on an environment over seeds")
    ev.add_argument("program")
    ev.add_argument("--env", required=True)
    ev.add_argument("--variant", default=None)
    ev.add_argument("--seeds", type=int, nargs="+", default=[42])
    ev.set_defaults(func=cmd_eval)
    dm = command("demo", "replay the recorded Pong run offline and print its episodes and champion")
    dm.add_argument("--quiet", action="store_true")
    dm.set_defaults(func=cmd_demo)

    from c2c import continuous, latency, results, transfer
    for name, text, add_arguments, run in [
        ("transfer", "Flappy Bird dynamics transfer: zero-shot, then refit the constants where it fails",
         transfer.add_arguments, transfer.run_cli),
        ("fit", "synthesize feature maps and fit them with ARS on a MuJoCo task",
         continuous.add_fit_arguments, continuous.run_fit_cli),
        ("eval-fit", "evaluate a stored continuous champion on seeds",
         continuous.add_eval_arguments, continuous.run_eval_cli),
        ("latency", "decision latency of the recorded champions, beside PPO and the paper's figures",
         latency.add_arguments, latency.run_cli),
        ("results", "every recorded run and champion beside the paper's tables",
         results.add_arguments, results.run_cli),
    ]:
        sp = command(name, text)
        add_arguments(sp)
        sp.set_defaults(func=run)

    # argparse wraps long subcommand names onto two lines; list them one per line ourselves.
    width = max(len(name) for name in sub.choices) + 2
    p.epilog = "commands:\n" + "\n".join(
        f"  {name:<{width}}{helps[name]}" for name in sub.choices)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted; everything recorded so far is kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
