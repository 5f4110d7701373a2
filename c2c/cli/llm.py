"""``c2c llm``: the cassette store's commands (pending, answer, show, verify)."""
from __future__ import annotations

import json
import sys
from pathlib import Path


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
