"""The one request type, the one response type, and the content key.

The key of a request is a hash of its canonical JSON (sorted keys, compact
separators, UTF-8) under a version tag. It depends on nothing but what the
request asks: not on the SDK version, HTTP headers, the API key, the machine or
the time. Change ``KEY_VERSION`` only when the request form itself changes.
The provider and model are part of the key; the base URL a request is sent to
is a deployment detail (the same model served elsewhere) and is not: cassette
provenance records it instead.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

KEY_VERSION = "v1"
PROVIDERS = ("anthropic", "openai")
CHARS_PER_TOKEN = 4


def canonical_json(obj: Any) -> bytes:
    """Sorted keys, no whitespace, UTF-8 (non-ASCII kept as is)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False).encode("utf-8")


@dataclass(frozen=True)
class Request:
    """Everything that decides what a model is asked.

    ``sample`` is an explicit index for drawing several replies to the same
    prompt: sample 0 and sample 1 are different requests with different keys.
    Sampling settings left at ``None`` mean the provider's default.
    """

    model: str
    messages: tuple[dict, ...]
    max_tokens: int
    system: str | None = None
    provider: str = "anthropic"
    temperature: float | None = None
    top_p: float | None = None
    top_k: int | None = None
    stop_sequences: tuple[str, ...] = ()
    sample: int = 0

    def __post_init__(self) -> None:
        if self.provider not in PROVIDERS:
            raise ValueError(f"unknown provider {self.provider!r}; known: {', '.join(PROVIDERS)}")
        if not self.model or not isinstance(self.model, str):
            raise ValueError("a request needs a model name, e.g. 'claude-haiku-4-5'")
        if not isinstance(self.max_tokens, int) or self.max_tokens <= 0:
            raise ValueError(f"max_tokens must be a positive int, got {self.max_tokens!r}")
        if not isinstance(self.sample, int) or self.sample < 0:
            raise ValueError(f"sample must be a non-negative int, got {self.sample!r}")
        msgs = tuple(_check_message(m, i) for i, m in enumerate(self.messages))
        if not msgs:
            raise ValueError("a request needs at least one message")
        object.__setattr__(self, "messages", msgs)
        object.__setattr__(self, "stop_sequences", tuple(self.stop_sequences))
        if self.temperature is not None:
            object.__setattr__(self, "temperature", float(self.temperature))
        if self.top_p is not None:
            object.__setattr__(self, "top_p", float(self.top_p))

    @classmethod
    def user(cls, prompt: str, *, model: str, max_tokens: int, **kw: Any) -> "Request":
        """A one-message request: the common case in c2c."""
        return cls(model=model, messages=({"role": "user", "content": prompt},),
                   max_tokens=max_tokens, **kw)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["messages"] = [dict(m) for m in self.messages]
        d["stop_sequences"] = list(self.stop_sequences)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Request":
        known = set(cls.__dataclass_fields__)
        extra = set(d) - known
        if extra:
            raise ValueError(f"request has unknown fields {sorted(extra)}")
        d = dict(d)
        d["messages"] = tuple(d.get("messages", ()))
        d["stop_sequences"] = tuple(d.get("stop_sequences", ()))
        return cls(**d)

    @property
    def key(self) -> str:
        return request_key(self)

    def prompt_text(self) -> str:
        """The exact text a human or a helper model is shown for a manual answer.

        For the usual one-message request without a system prompt this is the
        message itself, byte for byte.
        """
        if self.system is None and len(self.messages) == 1:
            return self.messages[0]["content"]
        parts = []
        if self.system is not None:
            parts.append(f"[system]\n{self.system}")
        for m in self.messages:
            parts.append(f"[{m['role']}]\n{m['content']}")
        return "\n\n".join(parts)

    def prompt_sha256(self) -> str:
        """The sha256 (hex) of :meth:`prompt_text` as UTF-8: what a manual answer was made for."""
        return hashlib.sha256(self.prompt_text().encode("utf-8")).hexdigest()


def _check_message(m: Any, i: int) -> dict:
    if not isinstance(m, dict) or set(m) != {"role", "content"}:
        raise ValueError(f"message {i} must be a dict with exactly 'role' and 'content', got {m!r:.80}")
    if m["role"] not in ("user", "assistant"):
        raise ValueError(f"message {i} has role {m['role']!r}; use 'user' or 'assistant'")
    if not isinstance(m["content"], str):
        raise ValueError(f"message {i} content must be a string")
    return {"role": m["role"], "content": m["content"]}


def request_key(request: Request) -> str:
    digest = hashlib.sha256(KEY_VERSION.encode() + b"\n" + canonical_json(request.to_dict()))
    return f"{KEY_VERSION}-{digest.hexdigest()[:32]}"


@dataclass(frozen=True)
class Response:
    """What came back: the text, why it stopped, token usage, who answered.

    ``stop_reason`` uses the Messages API's words: "end_turn", "max_tokens"
    (cut off at the request's limit: :attr:`truncated`), "stop_sequence" (with
    the one that matched in ``stop_sequence``), or what else a provider said.
    """

    text: str
    stop_reason: str | None
    usage: dict = field(default_factory=dict)   # input_tokens, output_tokens
    model: str | None = None
    stop_sequence: str | None = None

    @property
    def truncated(self) -> bool:
        """The reply was cut off at max_tokens."""
        return self.stop_reason == "max_tokens"

    def to_dict(self) -> dict:
        d = asdict(self)
        if d["stop_sequence"] is None:       # written only when one matched: older cassettes keep their form
            del d["stop_sequence"]
        d["truncated"] = self.truncated
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Response":
        return cls(text=d["text"], stop_reason=d.get("stop_reason"),
                   usage=dict(d.get("usage") or {}), model=d.get("model"),
                   stop_sequence=d.get("stop_sequence"))


def estimate_tokens(text: str) -> int:
    """c2c's one token estimate, used wherever no real count exists: ceil(characters / 4).

    Characters are Python ``str`` characters (code points). It sizes manual
    replies against ``max_tokens`` and fills the usage of manual cassettes
    (flagged ``usage_estimated``). Real tokenizers differ; this rule is fixed
    so that every estimate in the store is made the same way.
    """
    return math.ceil(len(text) / CHARS_PER_TOKEN)


def cut_to_request(request: Request, text: str) -> tuple[str, str, str | None]:
    """``text`` as the API would have returned it for ``request``: (text, stop_reason, stop_sequence).

    Generation stops at whichever comes first: the first of the request's
    stop sequences to be completed (the text ends just before it, stop_reason
    "stop_sequence") or the ``max_tokens`` limit by :func:`estimate_tokens`
    (the text is cut to the longest prefix whose estimate is within the limit,
    stop_reason "max_tokens"). A stop sequence counts as reached only if the
    text up to its end fits within the limit. Otherwise the text is kept
    whole, stop_reason "end_turn".
    """
    first = None                                   # (end, start, sequence) of the first one completed
    for seq in request.stop_sequences:
        at = text.find(seq) if seq else -1
        if at >= 0 and (first is None or (at + len(seq), at) < first[:2]):
            first = (at + len(seq), at, seq)
    if first is not None and estimate_tokens(text[:first[0]]) <= request.max_tokens:
        return text[:first[1]], "stop_sequence", first[2]
    if estimate_tokens(text) > request.max_tokens:
        return text[:request.max_tokens * CHARS_PER_TOKEN], "max_tokens", None
    return text, "end_turn", None


def limit_finding(request: Request, response: Response, *, usage_estimated: bool = True) -> str | None:
    """Why ``response`` is not what the API could have returned for ``request``, or None.

    A reply that holds one of the request's stop sequences could not have come
    back (the API stops before it). A reply longer than ``max_tokens`` must be
    flagged truncated; its length is the reported ``output_tokens`` for a real
    API recording, else :func:`estimate_tokens` of the text.
    """
    for seq in request.stop_sequences:
        if seq and seq in response.text:
            return f"its reply contains the stop sequence {seq!r} (the API stops before it)"
    if response.truncated:
        return None
    reported = response.usage.get("output_tokens")
    if not usage_estimated and isinstance(reported, int):
        tokens, how = reported, "reported"
    else:
        tokens, how = estimate_tokens(response.text), "estimated"
    if tokens > request.max_tokens:
        return (f"its reply is {tokens} tokens ({how}; {len(response.text)} characters) but max_tokens is "
                f"{request.max_tokens}, and it is not marked truncated (stop_reason {response.stop_reason!r})")
    return None
