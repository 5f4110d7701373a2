"""The LLM boundary: one request type, one response type, a content-addressed cassette store."""
from c2c.llm.backend import (AnthropicBackend, LLMAuthError, LLMError, LLMRefused, LLMUnavailable,
                             TruncatedReplyWarning)
from c2c.llm.client import LLM, MODES, CassetteMiss, PendingAnswer, answer_pending, resolve_mode
from c2c.llm.store import Cassette, CassetteError, CassetteStore
from c2c.llm.types import KEY_VERSION, Request, Response, canonical_json, request_key

__all__ = ["AnthropicBackend", "LLMAuthError", "LLMError", "LLMRefused", "LLMUnavailable",
           "TruncatedReplyWarning", "LLM", "MODES", "CassetteMiss", "PendingAnswer", "answer_pending",
           "resolve_mode", "Cassette", "CassetteError", "CassetteStore", "KEY_VERSION", "Request",
           "Response", "canonical_json", "request_key"]
