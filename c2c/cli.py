"""The ``c2c`` command. Each subcommand is a thin layer over the library."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# Subcommands that later work fills in. They say so and exit non-zero; none pretends.
NOT_YET = {
    "synthesize": ("run the discrete revision loop on a game", "issue 4"),
    "replay": ("re-run a recorded run from its cassettes and check every episode", "issue 4"),
    "eval": ("evaluate a program on an environment over seeds", "issue 4"),
    "demo": ("replay the recorded Pong run offline and print its episodes", "issue 4"),
    "transfer": ("Flappy Bird dynamics transfer with constant refitting", "issue 5"),
    "fit": ("synthesize feature maps and fit them with ARS on a MuJoCo task", "issue 6"),
    "eval-fit": ("evaluate a stored continuous champion on seeds", "issue 6"),
    "latency": ("measure decision latency of recorded champions", "issue 7"),
    "results": ("every recorded result beside the paper's", "issue 7"),
}
EXIT_NOT_IMPLEMENTED = 3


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


def _not_yet(name: str):
    def run(args) -> int:
        what, issue = NOT_YET[name]
        print(f"c2c {name}: not implemented yet ({issue}: {what}). Nothing was run.", file=sys.stderr)
        return EXIT_NOT_IMPLEMENTED
    return run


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

    for name, (what, issue) in NOT_YET.items():
        sp = command(name, f"[not yet: {issue}] {what}")
        sp.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        sp.set_defaults(func=_not_yet(name))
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
