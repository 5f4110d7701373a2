"""The one request type, the one response type, and the content key.

The key of a request is a hash of its canonical JSON (sorted keys, compact
separators, UTF-8) under a version tag. It depends on nothing but what the
request asks: not on the SDK version, HTTP headers, the API key, the machine or
the time. Change ``KEY_VERSION`` only when the request form itself changes.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Any

KEY_VERSION = "v1"
PROVIDERS = ("anthropic",)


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
    """What came back: the text, why it stopped, token usage, who answered."""

    text: str
    stop_reason: str | None
    usage: dict = field(default_factory=dict)   # input_tokens, output_tokens
    model: str | None = None

    @property
    def truncated(self) -> bool:
        """The reply was cut off at max_tokens."""
        return self.stop_reason == "max_tokens"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["truncated"] = self.truncated
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Response":
        return cls(text=d["text"], stop_reason=d.get("stop_reason"),
                   usage=dict(d.get("usage") or {}), model=d.get("model"))


def estimate_tokens(text: str) -> int:
    """A rough token count (about 4 characters a token) where no real count exists."""
    return max(1, round(len(text) / 4))
