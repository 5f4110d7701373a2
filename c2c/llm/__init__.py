"""The LLM boundary: one request type, one response type, a content-addressed cassette store."""
from c2c.llm.backend import (AnthropicBackend, LLMAuthError, LLMError, LLMRefused, LLMUnavailable, OpenAIBackend,
                             TruncatedReplyWarning, is_loopback, make_backend)
from c2c.llm.client import (LLM, MODES, CassetteMiss, PendingAnswer, PromptChanged, answer_pending, resolve_mode,
                            resolve_provider)
from c2c.llm.store import Cassette, CassetteError, CassetteStore
from c2c.llm.types import (KEY_VERSION, PROVIDERS, Request, Response, canonical_json, cut_to_request,
                           estimate_tokens, limit_finding, request_key)

__all__ = ["AnthropicBackend", "LLMAuthError", "LLMError", "LLMRefused", "LLMUnavailable", "OpenAIBackend",
           "TruncatedReplyWarning", "is_loopback", "make_backend", "LLM", "MODES", "CassetteMiss",
           "PendingAnswer", "PromptChanged", "answer_pending", "resolve_mode", "resolve_provider", "Cassette",
           "CassetteError", "CassetteStore", "KEY_VERSION", "PROVIDERS", "Request", "Response", "canonical_json",
           "cut_to_request", "estimate_tokens", "limit_finding", "request_key"]
