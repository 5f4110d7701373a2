"""Every LLM call in c2c goes through :class:`LLM`, a record/replay cache.

Modes (argument, else ``$C2C_LLM``, else ``replay``):

- ``replay``  never touches the network; a miss is an error naming the key,
  the nearest recorded request, what differs, and how to record;
- ``record``  a miss calls the live backend and stores the reply;
- ``rewrite`` always calls and overwrites the cassette;
- ``live``    calls and stores nothing;
- ``manual``  a miss writes the exact prompt to ``cassettes/pending/`` and
  stops with the command that answers it (``c2c llm answer KEY FILE``).
"""
from __future__ import annotations

import os

from c2c.llm.backend import AnthropicBackend
from c2c.llm.store import Cassette, CassetteStore, now_iso
from c2c.llm.types import Request, Response, request_key

MODES = ("replay", "record", "rewrite", "live", "manual")


class CassetteMiss(LookupError):
    """Replay found no cassette for a request."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class PendingAnswer(Exception):
    """Manual mode stopped at a prompt that waits for an answer."""

    def __init__(self, key: str, prompt_path: str):
        self.key = key
        self.prompt_path = prompt_path
        super().__init__(
            f"LLM call {key} needs a manual answer. The prompt is in {prompt_path}.\n"
            f"Store the reply with:  c2c llm answer {key} REPLY.txt\n"
            "then run the same command again: it continues from the recorded cassettes.")


def resolve_mode(mode: str | None) -> str:
    mode = mode or os.environ.get("C2C_LLM") or "replay"
    if mode not in MODES:
        raise ValueError(f"unknown LLM mode {mode!r} (from {'argument' if mode else '$C2C_LLM'}); "
                         f"use one of: {', '.join(MODES)}")
    return mode


class LLM:
    def __init__(self, mode: str | None = None, store: CassetteStore | None = None, backend=None):
        self.mode = resolve_mode(mode)
        self.store = store if store is not None else CassetteStore()
        self._backend = backend

    @property
    def backend(self):
        if self._backend is None:
            self._backend = AnthropicBackend()
        return self._backend

    def complete(self, request: Request) -> Cassette:
        key = request_key(request)
        if self.mode in ("replay", "record", "manual"):
            hit = self.store.get(key)
            if hit is not None:
                return hit
        if self.mode == "replay":
            raise CassetteMiss(key, self._miss_message(request, key))
        if self.mode == "manual":
            self.store.add_pending(request)
            raise PendingAnswer(key, str(self.store.prompt_path(key)))
        response, latency = self.backend(request)
        if self.mode == "live":
            provenance = {"source": getattr(self.backend, "name", "live"), "recorded_at": now_iso(),
                          "latency_s": round(latency, 4), "usage": dict(response.usage),
                          "usage_estimated": False, "stored": False}
            return Cassette(key, request, response, provenance)
        return self.store.save(request, response, source=getattr(self.backend, "name", "anthropic"),
                               latency_s=latency, usage_estimated=False)

    def _miss_message(self, request: Request, key: str) -> str:
        lines = [f"no cassette for LLM request {key} in {self.store.root} (mode replay, no network)."]
        near = self.store.nearest(request)
        if near is None:
            lines.append("The store holds no cassettes at all.")
        else:
            cassette, diffs = near
            lines.append(f"Nearest recorded request: {cassette.key}; what differs:")
            lines += [f"  - {d}" for d in diffs] or ["  - (nothing visible: sampling index or whitespace)"]
        lines.append("To record it: C2C_LLM=record with ANTHROPIC_API_KEY set, or C2C_LLM=manual "
                     "to answer the prompt by hand (c2c llm pending / c2c llm answer).")
        return "\n".join(lines)


def answer_pending(store: CassetteStore, key: str, text: str, *, model: str | None = None,
                   note: str | None = None) -> Cassette:
    """Store ``text`` verbatim as the reply to pending prompt ``key`` (provenance ``manual``)."""
    from c2c.llm.types import estimate_tokens
    request = store.pending_request(key)      # raises KeyError when nothing is pending
    usage = {"input_tokens": estimate_tokens(request.prompt_text()), "output_tokens": estimate_tokens(text)}
    response = Response(text=text, stop_reason="end_turn", usage=usage, model=model)
    cassette = store.save(request, response, source="manual", latency_s=None, usage_estimated=True,
                          note=note or "answered through c2c's manual backend, not recorded from the API")
    store.clear_pending(key)
    return cassette
