"""Every LLM call in c2c goes through :class:`LLM`, a record/replay cache.

Modes (argument, else ``$C2C_LLM``, else ``replay``):

- ``replay``  never touches the network; a miss is an error naming the key,
  the nearest recorded request, what differs, and how to record;
- ``record``  a miss calls the live backend and stores the reply;
- ``rewrite`` always calls and overwrites the cassette;
- ``live``    calls and stores nothing;
- ``manual``  a miss writes the exact prompt to ``cassettes/pending/`` and
  stops with the command that answers it (``c2c llm answer KEY FILE``).

The provider (argument, else ``$C2C_PROVIDER``) is the one every request is
sent to and keyed under: when set, a request made for another provider is
completed as the same request for this one. Unset, each request goes to its
own provider (``anthropic`` unless it says otherwise). The base URL (argument,
else ``$C2C_BASE_URL``, else the provider's own API) is where live calls go;
it is not part of the key, and provenance records it.

A cassette returned from the store rather than from a call is marked
``replayed`` (run records book the time of such calls apart).
"""
from __future__ import annotations

import dataclasses
import os

from c2c.errors import EXIT_CASSETTE_MISS, BadValue, C2CError
from c2c.llm.backend import make_backend
from c2c.llm.store import Cassette, CassetteStore, now_iso
from c2c.llm.types import PROVIDERS, Request, Response, cut_to_request, estimate_tokens, request_key

MODES = ("replay", "record", "rewrite", "live", "manual")


class CassetteMiss(C2CError, LookupError):
    """Replay found no cassette for a request (exit code 3 from the command)."""

    exit_code = EXIT_CASSETTE_MISS

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class PendingAnswer(Exception):
    """Manual mode stopped at a prompt that waits for an answer."""

    def __init__(self, key: str, prompt_path: str):
        self.key = key
        self.prompt_path = prompt_path
        super().__init__(
            f"LLM call {key} needs a manual answer. The prompt is in {prompt_path}\n"
            f"(or export it with its sha256: c2c llm pending --export DIR).\n"
            f"Store the reply with:  c2c llm answer {key} REPLY.txt --answered-by NAME\n"
            "then run the same command again: it continues from the recorded cassettes.")


def resolve_mode(mode: str | None) -> str:
    source = "--llm" if mode else "$C2C_LLM"
    mode = mode or os.environ.get("C2C_LLM") or "replay"
    if mode not in MODES:
        raise BadValue(f"unknown LLM mode {mode!r} (from {source}); use one of: {', '.join(MODES)}")
    return mode


def resolve_provider(provider: str | None) -> str | None:
    provider = provider or os.environ.get("C2C_PROVIDER") or None
    if provider is not None and provider not in PROVIDERS:
        raise ValueError(f"unknown LLM provider {provider!r}; use one of: {', '.join(PROVIDERS)}")
    return provider


class LLM:
    def __init__(self, mode: str | None = None, store: CassetteStore | None = None, backend=None, *,
                 provider: str | None = None, base_url: str | None = None):
        self.mode = resolve_mode(mode)
        self.store = store if store is not None else CassetteStore()
        self.provider = resolve_provider(provider)
        self.base_url = base_url or os.environ.get("C2C_BASE_URL") or None
        self._backend = backend          # one backend for every provider (tests), else one per provider
        self._backends: dict = {}

    @property
    def backend(self):
        """The live backend of this LLM's provider (anthropic when none is set)."""
        return self.backend_for(self.provider or "anthropic")

    def backend_for(self, provider: str):
        if self._backend is not None:
            return self._backend
        if provider not in self._backends:
            self._backends[provider] = make_backend(provider, self.base_url)
        return self._backends[provider]

    def complete(self, request: Request) -> Cassette:
        if self.provider is not None and request.provider != self.provider:
            request = dataclasses.replace(request, provider=self.provider)
        key = request_key(request)
        if self.mode in ("replay", "record", "manual"):
            hit = self.store.get(key)
            if hit is not None:
                return dataclasses.replace(hit, replayed=True)
        if self.mode == "replay":
            raise CassetteMiss(key, self._miss_message(request, key))
        if self.mode == "manual":
            self.store.add_pending(request)
            raise PendingAnswer(key, str(self.store.prompt_path(key)))
        backend = self.backend_for(request.provider)
        response, latency = backend(request)
        estimated = not response.usage        # a server that reports no usage: estimate it, and say so
        if estimated:
            response = dataclasses.replace(response, usage=estimated_usage(request, response.text))
        source = getattr(backend, "name", request.provider)
        endpoint = getattr(backend, "endpoint", None)
        if self.mode == "live":
            provenance = {"source": source, "recorded_at": now_iso(),
                          "latency_s": round(latency, 4), "usage": dict(response.usage),
                          "usage_estimated": estimated, "stored": False}
            if endpoint:
                provenance["base_url"] = endpoint
            return Cassette(key, request, response, provenance)
        return self.store.save(request, response, source=source, latency_s=latency, usage_estimated=estimated,
                               extra={"base_url": endpoint})

    def _miss_message(self, request: Request, key: str) -> str:
        lines = [f"no cassette for LLM request {key} in {self.store.root} (mode replay, no network)."]
        near = self.store.nearest(request)
        if near is None:
            lines.append("The store holds no cassettes at all.")
        else:
            cassette, diffs = near
            lines.append(f"Nearest recorded request: {cassette.key}; what differs:")
            lines += [f"  - {d}" for d in diffs] or ["  - (nothing visible: sampling index or whitespace)"]
        key_env = "OPENAI_API_KEY" if request.provider == "openai" else "ANTHROPIC_API_KEY"
        lines.append(f"To record it: C2C_LLM=record with {key_env} set (or --base-url a local server), or "
                     "C2C_LLM=manual to answer the prompt by hand (c2c llm pending / c2c llm answer).")
        return "\n".join(lines)


class PromptChanged(ValueError):
    """A manual answer was made for another text than the prompt now pending under its key."""


def estimated_usage(request: Request, text: str) -> dict:
    """Token usage by :func:`~c2c.llm.types.estimate_tokens`, where no real count exists."""
    return {"input_tokens": estimate_tokens(request.prompt_text()), "output_tokens": estimate_tokens(text)}


def answer_pending(store: CassetteStore, key: str, text: str, *, answered_by: str, model: str | None = None,
                   prompt_sha256: str | None = None, note: str | None = None) -> Cassette:
    """Store ``text`` as the reply to pending prompt ``key`` (provenance ``manual``), as the API would.

    The reply is cut as the API would cut it for this request
    (:func:`~c2c.llm.types.cut_to_request`: at the first stop sequence, or at
    ``max_tokens`` by the token estimate, then flagged truncated); otherwise it
    is stored verbatim. ``answered_by`` (required) names who wrote it and is kept
    in provenance with the sha256 of the prompt text. With ``prompt_sha256``
    (the hash of the text the answer was made for) a changed prompt is refused
    with :class:`PromptChanged`.
    """
    if not isinstance(answered_by, str) or not answered_by.strip():
        raise ValueError("a manual answer needs answered_by: who wrote the reply (a model name, or a person), "
                         "e.g. answered_by='claude-opus-4-1 (fresh context)'")
    request = store.pending_request(key)      # raises KeyError when nothing is pending
    current = request.prompt_sha256()
    if prompt_sha256 is not None and prompt_sha256.strip().lower() != current:
        raise PromptChanged(
            f"the reply was made for a prompt with sha256 {prompt_sha256.strip().lower()}, but the prompt now "
            f"pending under {key} has sha256 {current}: answer the current prompt "
            f"(c2c llm pending --export DIR writes it with its hash)")
    kept, stop_reason, stop_sequence = cut_to_request(request, text)
    response = Response(text=kept, stop_reason=stop_reason, usage=estimated_usage(request, kept),
                        model=model or answered_by.strip(), stop_sequence=stop_sequence)
    extra = {"answered_by": answered_by.strip(), "prompt_sha256": current}
    if kept != text:
        extra["cut"] = {"reason": stop_reason, "chars_given": len(text), "chars_kept": len(kept),
                        "rule": "estimate_tokens: ceil(characters / 4)"}
    cassette = store.save(request, response, source="manual", latency_s=None, usage_estimated=True,
                          note=note or "answered through c2c's manual backend, not recorded from the API",
                          extra=extra)
    store.clear_pending(key)
    return cassette
