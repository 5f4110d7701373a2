"""The ``c2c`` command. Each subcommand is a thin layer over the library."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

DEMO_RUN = "runs/pong"             # in the fixtures folder (c2c.paths.fixtures)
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
    from c2c.llm import CassetteError
    for key in keys:
        try:
            req = store.pending_request(key)
        except CassetteError as e:
            print(f"c2c llm pending: {e}", file=sys.stderr)
            return 1
        print(f"{key}  provider={req.provider} model={req.model} sample={req.sample} max_tokens={req.max_tokens} "
              f"chars={len(req.prompt_text())}  prompt: {store.prompt_path(key)}")
    if args.export:
        written = store.export_pending(args.export)
        print(f"\nexported {len(written)} prompt(s) to {args.export}: KEY.txt is the exact text to answer, "
              "KEY.json its key, model, max_tokens, stop sequences and sha256")
        print("answer one with:  c2c llm answer KEY REPLY.txt --answered-by NAME "
              f"--sidecar {Path(args.export) / 'KEY.json'}")
    else:
        print("\nexport them with:  c2c llm pending --export DIR")
        print("answer one with:  c2c llm answer KEY REPLY.txt --answered-by NAME")
    return 0


def cmd_llm_answer(args) -> int:
    from c2c.llm import CassetteError, PromptChanged, answer_pending

    def refuse(why: str) -> int:
        print(f"c2c llm answer: refused: {why}", file=sys.stderr)
        return 2

    store = _store(args)
    pending = store.pending_keys()
    hits = [k for k in pending if k == args.key or k.startswith(args.key)]
    if len(hits) != 1:
        why = "no prompt is pending under that key" if not hits else f"the prefix matches {len(hits)} pending prompts"
        return refuse(f"{why} ({args.key}). `c2c llm pending` lists the waiting prompts.")
    key = hits[0]
    if not args.answered_by or not args.answered_by.strip():
        return refuse("say who wrote the reply with --answered-by NAME (a model name such as "
                      "'claude-opus-4-1', or a person); it is stored in the cassette's provenance")
    expected = args.prompt_sha256
    if args.sidecar:
        try:
            sidecar = json.loads(Path(args.sidecar).read_text(encoding="utf-8"))
            side_key, side_hash = sidecar["key"], sidecar["sha256"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            return refuse(f"cannot read the sidecar {args.sidecar} ({type(e).__name__}: {e}); it is the KEY.json "
                          "that `c2c llm pending --export DIR` wrote")
        if side_key != key:
            return refuse(f"the sidecar {args.sidecar} is for {side_key}, not {key}")
        if expected is not None and expected.strip().lower() != str(side_hash).lower():
            return refuse("--prompt-sha256 and the sidecar's sha256 differ")
        expected = str(side_hash)
    path = Path(args.file)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        print(f"c2c llm answer: cannot read {path}: {e}", file=sys.stderr)
        return 2
    if not text.strip():
        return refuse(f"{path} is empty")
    try:
        request = store.pending_request(key)
    except CassetteError as e:
        return refuse(str(e))
    if text == request.prompt_text():
        return refuse(f"{path} holds the prompt itself, not a reply to it")
    try:
        cassette = answer_pending(store, key, text, answered_by=args.answered_by, model=args.model,
                                  prompt_sha256=expected)
    except PromptChanged as e:
        return refuse(str(e))
    r = cassette.response
    how = "verbatim"
    if r.stop_reason == "max_tokens":
        how = (f"CUT at max_tokens={cassette.request.max_tokens} (estimate: ceil(characters / 4)): kept "
               f"{len(r.text)} of {len(text)} characters, stored flagged truncated")
    elif r.stop_reason == "stop_sequence":
        how = f"cut before the stop sequence {r.stop_sequence!r}: kept {len(r.text)} of {len(text)} characters"
    print(f"stored {cassette.key} ({how}; answered by {cassette.provenance['answered_by']}, provenance manual) "
          f"in {store.path(cassette.key)}")
    return 0


def cmd_llm_show(args) -> int:
    from c2c.runs import answered_by
    store = _store(args)
    try:
        key = store.resolve(args.key)
    except KeyError as e:
        print(f"c2c llm show: {e.args[0]}", file=sys.stderr)
        return 2
    if key in store:
        c = store.load(key)
        print(f"key: {c.key}\nprovenance: {json.dumps(c.provenance)}\nprovider: {c.request.provider}  "
              f"model asked: {c.request.model}  answered by: {answered_by(c)}  "
              f"sample: {c.request.sample}  max_tokens: {c.request.max_tokens}")
        print(f"response: stop_reason={c.response.stop_reason} truncated={c.response.truncated} "
              f"usage={c.response.usage} model={c.response.model}")
        print("\n===== prompt =====\n" + c.request.prompt_text())
        print("\n===== reply =====\n" + c.response.text)
    else:
        req = store.pending_request(key)
        print(f"key: {key} (pending: waiting for a manual answer)  sha256: {req.prompt_sha256()}\n\n"
              f"===== prompt =====\n{req.prompt_text()}")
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
    over = store.limit_findings()
    if over:
        print(f"\nover the request's limit: {len(over)} cassette(s) hold a reply the API could not have returned "
              "for its request (longer than max_tokens by the estimate ceil(characters / 4) and not marked "
              "truncated, or containing a stop sequence):")
        for line in over:
            print(f"OVER {line}")
        print("Re-record them (C2C_LLM=rewrite), or answer them again through `c2c llm answer`, which cuts a "
              "reply at the limit." + ("" if args.strict else " (exit status 0: pass --strict to fail on these)"))
        if args.strict:
            return 1
    else:
        print("every reply is within its request's max_tokens and stop sequences")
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
        end = (ep["stopped"] or {}).get("message") or ("cap" if ep["truncated"] else "won" if ep["won"] else
                                                        "lost" if ep["lost"] else "ended")
        print(f"{seed:>6} {ep['score']!s:>8} {ep['ticks']!s:>7} {ep['fallbacks']!s:>9}  {end}")
    return 0


def cmd_results(args) -> int:
    from c2c import results
    from c2c.llm.store import atomic_write_json
    reactivity = None
    if args.measure_latency:
        from c2c import latency
        reactivity = latency.measure_reactivity()
        atomic_write_json(results.REACTIVITY, reactivity, allow_nan=False)
    result = results.collect(reevaluate=args.reevaluate, reactivity=reactivity)
    print(results.table(result))
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


def add_conventions_argument(p: argparse.ArgumentParser) -> None:
    """--conventions: c2c's documented state schema, or the reference implementation's (Atari)."""
    from c2c.schema import CONVENTIONS
    p.add_argument("--conventions", choices=CONVENTIONS, default=None,
                   help="Atari observations: c2c (default; box centres, velocities per decision) or reference "
                        "(the reference implementation's: top-left corners, last-frame velocities, its episode "
                        "rules and object API), to run controllers written for it; Flappy Bird is the same "
                        "under both")


def add_provider_arguments(p: argparse.ArgumentParser) -> None:
    """--provider and --base-url: where the LLM calls of a command go."""
    from c2c.llm import PROVIDERS
    p.add_argument("--provider", choices=PROVIDERS, default=None,
                   help="the LLM provider, part of every cassette key (default: $C2C_PROVIDER, else anthropic); "
                        "openai serves any chat-completions server")
    p.add_argument("--base-url", default=None, metavar="URL",
                   help="where live calls go, e.g. http://127.0.0.1:8000/v1 for a local server (default: "
                        "$C2C_BASE_URL, else the provider's API); not part of the key, kept in provenance")


def cmd_doctor(args) -> int:
    from c2c import sandbox
    report = sandbox.layers()
    print("containment layers of a contained child on this machine:")
    for name, state in report["layers"].items():
        print(f"  {name:<32} {state}")
    print("what a probe child meets under them:")
    for name, value in report["probe"].items():
        print(f"  {name:<32} {value}")
    off = [n for n, s in report["layers"].items() if s != "on"]
    if off:
        print(f"warning: {len(off)} layer(s) unavailable here: {', '.join(off)}; the others still hold")
    return 0


def _with_llm_target(run):
    """``run`` with its --provider/--base-url (when it has them) reaching every LLM it builds, and its
    worker processes, as $C2C_PROVIDER/$C2C_BASE_URL for the length of the command."""
    import functools
    import os

    @functools.wraps(run)
    def wrapped(args):
        saved = {var: os.environ.get(var) for var in ("C2C_PROVIDER", "C2C_BASE_URL")}
        for flag, var in (("provider", "C2C_PROVIDER"), ("base_url", "C2C_BASE_URL")):
            if getattr(args, flag, None):
                os.environ[var] = getattr(args, flag)
        try:
            return run(args)
        finally:
            for var, value in saved.items():
                if value is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = value
    return wrapped


def build_parser() -> argparse.ArgumentParser:
    from c2c.errors import EXIT_CODES_HELP
    p = argparse.ArgumentParser(prog="c2c", description="Code to Control: LLM-written controllers that run as policies.",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--debug", action="store_true", help="on an error, show the traceback instead of one line")
    p.add_argument("--cassettes", dest="global_cassettes", default=None, metavar="DIR",
                   help="the cassette folder (default: $C2C_CASSETTES, ./cassettes, the checkout's, or the copy "
                        "installed with c2c)")
    p.add_argument("--fixtures", dest="global_fixtures", default=None, metavar="DIR",
                   help="the fixtures folder: recorded runs, baselines, results (default: $C2C_FIXTURES, "
                        "./fixtures, the checkout's, or the copy installed with c2c)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True, help="one of the commands below")
    helps: dict[str, str] = {}

    def command(name: str, help: str, **kw) -> argparse.ArgumentParser:
        helps[name] = help
        return sub.add_parser(name, description=help, **kw)

    llm = command("llm", "the LLM record/replay cache: pending, answer, show, verify")
    llm.add_argument("--cassettes", default=None, help="cassette folder (default: $C2C_CASSETTES or ./cassettes)")
    lsub = llm.add_subparsers(dest="llm_command", metavar="ACTION", required=True)
    pe = lsub.add_parser("pending", help="prompts waiting for a manual answer")
    pe.add_argument("--export", default=None, metavar="DIR",
                    help="write each prompt's exact text to DIR/KEY.txt with a DIR/KEY.json sidecar (key, model, "
                         "max_tokens, stop sequences, sha256)")
    pe.set_defaults(func=cmd_llm_pending)
    a = lsub.add_parser("answer", help="store FILE's text as the reply to a pending prompt, cut as the API would "
                                       "cut it (max_tokens, stop sequences)")
    a.add_argument("key")
    a.add_argument("file")
    a.add_argument("--answered-by", default=None, metavar="NAME",
                   help="required: who wrote the reply (a model name, or a person); kept in provenance")
    a.add_argument("--prompt-sha256", default=None, metavar="HEX",
                   help="the sha256 of the prompt text the reply was made for; refused if the prompt differs")
    a.add_argument("--sidecar", default=None, metavar="FILE",
                   help="the KEY.json written by `pending --export`: checks its key and sha256")
    a.add_argument("--model", default=None, help="the model id to store as the response model "
                                                   "(default: the --answered-by name)")
    a.set_defaults(func=cmd_llm_answer)
    s = lsub.add_parser("show", help="show a cassette or pending prompt by key or unique prefix")
    s.add_argument("key")
    s.set_defaults(func=cmd_llm_show)
    v = lsub.add_parser("verify", help="check every cassette parses, matches its key, holds no credential; "
                                       "list replies over their request's limit")
    v.add_argument("--strict", action="store_true", help="also fail (exit 1) when a reply is over its request's limit")
    v.set_defaults(func=cmd_llm_verify)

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
    add_provider_arguments(sy)
    sy.add_argument("--seed", type=int, default=42)
    sy.add_argument("--sample", type=int, default=0,
                    help="which independent run (default 0): the sample index of every request, so run 1 asks "
                         "for fresh replies to the same prompts and records distinct cassettes")
    sy.add_argument("--out", default=None, help="run folder (default runs/GAME-sSEED)")
    sy.add_argument("--env-options", default=None, help="JSON dict of env options, e.g. '{\"variant\": \"heavy\"}'")
    add_conventions_argument(sy)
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
    ev.add_argument("--time-limit", type=float, default=None, metavar="S",
                    help="seconds per episode (default: 30 s plus 5 ms per decision of the episode cap)")
    add_conventions_argument(ev)
    ev.set_defaults(func=cmd_eval)
    dr = command("doctor", "which containment layers hold on this machine, shown by a probe child")
    dr.set_defaults(func=cmd_doctor)
    dm = command("demo", "replay the recorded Pong run offline and print its episodes and champion")
    dm.add_argument("--quiet", action="store_true")
    dm.set_defaults(func=cmd_demo)

    from c2c import baselines, continuous, latency, transfer
    for name, text, add_arguments, run in [
        ("baseline", "measure a uniform random or a PPO baseline on an Atari game (stored in fixtures/baselines)",
         baselines.add_arguments, baselines.run_cli),
        ("transfer", "Flappy Bird dynamics transfer: zero-shot, then refit the constants where it fails",
         transfer.add_arguments, transfer.run_cli),
        ("fit", "synthesize feature maps and fit them with ARS on a MuJoCo task",
         continuous.add_fit_arguments, continuous.run_fit_cli),
        ("eval-fit", "evaluate a stored continuous champion on seeds",
         continuous.add_eval_arguments, continuous.run_eval_cli),
        ("latency", "decision latency of the recorded champions, beside PPO and the paper's figures",
         latency.add_arguments, latency.run_cli),
    ]:
        sp = command(name, text)
        add_arguments(sp)
        sp.set_defaults(func=_with_llm_target(run))

    rs = command("results", "every recorded run and champion beside the paper's tables")
    rs.add_argument("--reevaluate", action="store_true",
                    help="play every champion again from its stored program and show the fresh figure")
    rs.add_argument("--json", default=None, metavar="FILE", help="also write the full result as JSON")
    rs.add_argument("--measure-latency", action="store_true",
                    help="time every discrete champion's decisions now (as c2c latency does) and store them "
                         "in fixtures/latency/champions.json; otherwise the stored timings are shown")
    rs.set_defaults(func=cmd_results)

    # argparse wraps long subcommand names onto two lines; list them one per line ourselves.
    width = max(len(name) for name in sub.choices) + 2
    p.epilog = "commands:\n" + "\n".join(
        f"  {name:<{width}}{helps[name]}" for name in sub.choices) + "\n\n" + EXIT_CODES_HELP
    return p


def _terminate(signum, frame):
    """SIGTERM ends the command the way Ctrl-C does: running children killed, records kept."""
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    import signal

    from c2c import sandbox
    from c2c.errors import EXIT_INTERRUPTED, C2CError, one_line
    args = build_parser().parse_args(argv)
    # Set before any command imports the modules that read them (c2c.paths).
    for value, variable in ((args.global_cassettes, "C2C_CASSETTES"), (args.global_fixtures, "C2C_FIXTURES")):
        if value:
            os.environ[variable] = str(Path(value).resolve())
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        sandbox.kill_all()
        print("interrupted; everything recorded so far is kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except C2CError as e:
        if args.debug:
            raise
        print(f"c2c {args.command}: {one_line(e)}", file=sys.stderr)
        return e.exit_code
    finally:
        signal.signal(signal.SIGTERM, previous)
