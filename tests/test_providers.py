"""What both live backends do the same way, through each real SDK over real HTTP to a loopback server.

Retries on 429 and 5xx (until they run out, storing nothing), no retry on a bad
key or a refused request, and a reply cut at the length limit flagged as
truncated. Each provider's own behaviour is in test_anthropic.py / test_openai.py.
"""
from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from typing import Callable

import pytest

import test_anthropic
import test_openai
from c2c.llm import LLM, CassetteStore, LLMAuthError, LLMRefused, LLMUnavailable, TruncatedReplyWarning
from conftest import error_body, message_body

FAST = {"retry-after-ms": "5"}                # the SDK honours it: retries take milliseconds
CUT = "```python\ndef policy(s):\n    ret"


@dataclass(frozen=True)
class Provider:
    name: str
    backend: Callable
    request: Callable
    ok: Callable[[str], dict]            # a successful reply's body
    cut: dict                            # a reply cut at max_tokens (64)
    error: Callable[[str, str], dict]
    server_error: str                    # the error type of a 500
    bad_key: tuple[str, str]             # (error type, message) of a 401
    key_env: str

    def llm(self, api, tmp_path, retries=2):
        return LLM("record", CassetteStore(tmp_path), self.backend(api, retries=retries))


PROVIDERS = [
    Provider("anthropic", test_anthropic.backend, test_anthropic.request, message_body,
             message_body(CUT, stop_reason="max_tokens", output_tokens=64), error_body, "api_error",
             ("authentication_error", "invalid x-api-key"), "ANTHROPIC_API_KEY"),
    Provider("openai", test_openai.backend, test_openai.request, test_openai.chat_body,
             test_openai.chat_body(CUT, finish_reason="length", completion_tokens=64), test_openai.error_body,
             "server_error", ("invalid_request_error", "Incorrect API key provided"), "OPENAI_API_KEY"),
]


@pytest.fixture(params=PROVIDERS, ids=[p.name for p in PROVIDERS])
def provider(request):
    return request.param


def test_rate_limit_then_success_is_retried(provider, messages_api, tmp_path):
    messages_api.script = [(429, provider.error("rate_limit_error", "slow down"), FAST),
                           (429, provider.error("rate_limit_error", "slow down"), FAST),
                           (200, provider.ok("fine"), {})]
    c = provider.llm(messages_api, tmp_path, retries=3).complete(provider.request())
    assert c.response.text == "fine"
    assert len(messages_api.received) == 3


def test_server_errors_until_retries_run_out(provider, messages_api, tmp_path):
    messages_api.script = [(500, provider.error(provider.server_error, "boom"), FAST)]
    llm = provider.llm(messages_api, tmp_path)
    with pytest.raises(LLMUnavailable, match="500.*after 2 retries"):
        llm.complete(provider.request())
    assert len(messages_api.received) == 3              # first try + 2 retries
    assert llm.store.keys() == []                       # nothing half-stored


def test_bad_key_is_a_clear_error_without_retry(provider, messages_api, tmp_path):
    messages_api.script = [(401, provider.error(*provider.bad_key), {})]
    with pytest.raises(LLMAuthError, match=f"rejected the key.*{provider.key_env}"):
        provider.llm(messages_api, tmp_path, retries=3).complete(provider.request())
    assert len(messages_api.received) == 1


def test_refused_request_is_not_retried(provider, messages_api, tmp_path):
    messages_api.script = [(400, provider.error("invalid_request_error", "max_tokens too large"), {})]
    with pytest.raises(LLMRefused, match="max_tokens too large"):
        provider.llm(messages_api, tmp_path, retries=3).complete(provider.request())
    assert len(messages_api.received) == 1


def test_a_reply_cut_at_the_length_limit_is_flagged_truncated(provider, messages_api, tmp_path):
    messages_api.script = [(200, provider.cut, {})]
    llm = provider.llm(messages_api, tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = llm.complete(provider.request())
    assert c.response.truncated and c.response.stop_reason == "max_tokens"
    assert any(issubclass(w.category, TruncatedReplyWarning) for w in caught)
    assert json.loads(llm.store.path(c.key).read_text())["response"]["truncated"] is True
