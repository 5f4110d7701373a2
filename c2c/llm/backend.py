"""The live backends: the official anthropic and openai SDKs.

Both behave the same way. Retries with exponential backoff on 429, 5xx,
connection errors and timeouts are the SDK's own (``max_retries``); a bad key
(401), a forbidden or malformed request (400/403/404/413/422) is raised at once
as a clear error. A reply cut off at ``max_tokens`` comes back with stop_reason
"max_tokens" and a :class:`TruncatedReplyWarning`. A backend only turns a
:class:`Request` into a :class:`Response`; storing is not its job.

A client built for a loopback address (127.0.0.0/8, ::1, localhost) ignores
the proxy settings of the environment (HTTP_PROXY, HTTPS_PROXY, ALL_PROXY):
a proxy cannot reach this machine's own servers.
"""
from __future__ import annotations

import ipaddress
import os
import time
import warnings
from urllib.parse import urlsplit, urlunsplit

from c2c.errors import C2CError
from c2c.llm.types import Request, Response

DEFAULT_MAX_RETRIES = 4
DEFAULT_TIMEOUT_S = 300.0
OPENAI_URL = "https://api.openai.com/v1"
OPENAI_HOST = "api.openai.com"
NO_KEY_NEEDED = "not-needed"      # sent to servers other than OpenAI's own when OPENAI_API_KEY is unset


class LLMError(C2CError):
    """A live call failed; the message says why and what to do."""


class LLMAuthError(LLMError):
    pass


class LLMRefused(LLMError):
    pass


class LLMUnavailable(LLMError):
    pass


class TruncatedReplyWarning(UserWarning):
    pass


def is_loopback(url: str | None) -> bool:
    """Whether ``url`` names this machine: localhost, 127.0.0.0/8 or ::1."""
    host = urlsplit(url).hostname if url else None
    if not host:
        return False
    if host == "localhost" or host.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def public_url(url: str) -> str:
    """``url`` without any user:password part, as provenance may show it."""
    parts = urlsplit(url)
    if parts.username is None and parts.password is None:
        return url.rstrip("/")
    host = parts.hostname or ""
    netloc = f"[{host}]" if ":" in host else host
    if parts.port:
        netloc += f":{parts.port}"
    return urlunsplit(parts._replace(netloc=netloc)).rstrip("/")


class _SDKBackend:
    """What both backends share: the SDK client, its errors, and the truncation warning."""

    name = "?"
    key_env = "?"

    def __init__(self, api_key: str | None, base_url: str | None, max_retries: int, timeout_s: float):
        self.api_key = api_key if api_key is not None else os.environ.get(self.key_env)
        self.base_url = base_url
        self.max_retries = max_retries
        self.timeout_s = timeout_s
        self._client = None

    def _module(self):
        raise NotImplementedError

    def _new_client(self, sdk, http_client):
        raise NotImplementedError

    def _sdk(self):
        if self._client is None:
            sdk = self._module()
            # trust_env=False: no proxy from the environment for this machine's own servers
            http_client = sdk.DefaultHttpxClient(trust_env=False) if is_loopback(self.endpoint_hint) else None
            self._client = self._new_client(sdk, http_client)
        return self._client

    @property
    def endpoint_hint(self) -> str | None:
        return self.base_url

    @property
    def endpoint(self) -> str:
        """The base URL calls go to (for provenance; never holds a key)."""
        return public_url(str(self._sdk().base_url))

    def _create(self, client, request: Request):
        raise NotImplementedError

    def _parse(self, reply, request: Request) -> Response:
        raise NotImplementedError

    def __call__(self, request: Request) -> tuple[Response, float]:
        """Call the model; return the response and the wall-clock latency in seconds."""
        sdk = self._module()
        client = self._sdk()
        start = time.perf_counter()
        try:
            reply = self._create(client, request)
        except sdk.AuthenticationError as e:
            raise LLMAuthError(f"the API rejected the key (401): {_detail(e)}. "
                               f"Check {self.key_env}; nothing was retried or stored.") from e
        except sdk.RateLimitError as e:
            raise LLMUnavailable(f"still rate-limited (429) after {self.max_retries} retries: "
                                 f"{_detail(e)}. Wait and run again; the run resumes from its cassettes.") from e
        except sdk.InternalServerError as e:
            raise LLMUnavailable(f"the API kept failing ({e.status_code}) after {self.max_retries} "
                                 f"retries: {_detail(e)}. Run again later; recorded work is kept.") from e
        except sdk.APITimeoutError as e:
            raise LLMUnavailable(f"the call timed out {self.max_retries + 1} times "
                                 f"(timeout {self.timeout_s} s). Run again later.") from e
        except sdk.APIConnectionError as e:
            raise LLMUnavailable(f"could not reach the API at {self.endpoint} after {self.max_retries} "
                                 f"retries: {e}") from e
        except sdk.APIStatusError as e:
            raise LLMRefused(f"the API refused the request ({e.status_code}): {_detail(e)}. "
                             "It was not retried; fix the request (model name, max_tokens, size).") from e
        latency = time.perf_counter() - start
        response = self._parse(reply, request)
        if response.truncated:
            warnings.warn(f"the reply was cut off at max_tokens={request.max_tokens} "
                          f"({response.usage.get('output_tokens', '?')} tokens); it is stored flagged as truncated",
                          TruncatedReplyWarning, stacklevel=2)
        return response, latency


class AnthropicBackend(_SDKBackend):
    """The Messages API. Key: ``ANTHROPIC_API_KEY``."""

    name = "anthropic"
    key_env = "ANTHROPIC_API_KEY"

    def __init__(self, api_key: str | None = None, base_url: str | None = None,
                 max_retries: int = DEFAULT_MAX_RETRIES, timeout_s: float = DEFAULT_TIMEOUT_S):
        super().__init__(api_key, base_url, max_retries, timeout_s)

    @property
    def endpoint_hint(self) -> str | None:
        return self.base_url or os.environ.get("ANTHROPIC_BASE_URL")

    def _module(self):
        import anthropic
        return anthropic

    def _new_client(self, sdk, http_client):
        if not self.api_key:
            raise LLMAuthError(
                "no API key: set ANTHROPIC_API_KEY to call the model, or use C2C_LLM=replay "
                "(recorded cassettes) or C2C_LLM=manual (answer prompts by hand)")
        return sdk.Anthropic(api_key=self.api_key, base_url=self.base_url, max_retries=self.max_retries,
                             timeout=self.timeout_s, http_client=http_client)

    def _create(self, client, request: Request):
        kwargs = {"model": request.model, "max_tokens": request.max_tokens,
                  "messages": [dict(m) for m in request.messages]}
        if request.system is not None:
            kwargs["system"] = request.system
        if request.stop_sequences:
            kwargs["stop_sequences"] = list(request.stop_sequences)
        # The SDK takes sampling settings only through the request body.
        extra = {k: v for k in ("temperature", "top_p", "top_k")
                 if (v := getattr(request, k)) is not None}
        if extra:
            kwargs["extra_body"] = extra
        return client.messages.create(**kwargs)

    def _parse(self, message, request: Request) -> Response:
        text = "".join(getattr(b, "text", "") for b in message.content if getattr(b, "type", "") == "text")
        usage = {"input_tokens": message.usage.input_tokens, "output_tokens": message.usage.output_tokens}
        return Response(text=text, stop_reason=message.stop_reason, usage=usage, model=message.model,
                        stop_sequence=getattr(message, "stop_sequence", None) or None)


# chat-completions finish_reason -> the stop_reason words of Response
FINISH_REASONS = {"stop": "end_turn", "length": "max_tokens", "content_filter": "refusal",
                  "tool_calls": "tool_use", "function_call": "tool_use"}


class OpenAIBackend(_SDKBackend):
    """Any server that speaks OpenAI's chat-completions API: OpenAI itself, vLLM, llama.cpp, Ollama.

    ``base_url`` (else ``$OPENAI_BASE_URL``, else OpenAI's own) is where calls
    go. The key comes from ``OPENAI_API_KEY``; it is required for OpenAI's own
    API only: another server gets the placeholder "not-needed" when none is set.

    The request maps onto chat completions as: the system prompt becomes a
    first "system" message; ``max_tokens`` is sent as ``max_completion_tokens``
    to OpenAI's own API (its newer models take nothing else) and as
    ``max_tokens`` to other servers (what llama.cpp, Ollama and vLLM read);
    temperature and top_p as themselves, stop_sequences as ``stop``, top_k
    (no OpenAI parameter) in the body for servers that read it (vLLM,
    llama.cpp). finish_reason "length" becomes stop_reason "max_tokens".
    """

    name = "openai"
    key_env = "OPENAI_API_KEY"

    def __init__(self, api_key: str | None = None, base_url: str | None = None,
                 max_retries: int = DEFAULT_MAX_RETRIES, timeout_s: float = DEFAULT_TIMEOUT_S):
        super().__init__(api_key, base_url or os.environ.get("OPENAI_BASE_URL") or None, max_retries, timeout_s)

    @property
    def official(self) -> bool:
        """Calls go to OpenAI's own API (where a key is required)."""
        return self.base_url is None or urlsplit(self.base_url).hostname == OPENAI_HOST

    def _module(self):
        import openai
        return openai

    def _new_client(self, sdk, http_client):
        key = self.api_key
        if not key:
            if self.official:
                raise LLMAuthError(
                    "no API key: set OPENAI_API_KEY to call OpenAI's API, or point --base-url at a local "
                    "OpenAI-compatible server (no key needed), or use C2C_LLM=replay (recorded cassettes) "
                    "or C2C_LLM=manual (answer prompts by hand)")
            key = NO_KEY_NEEDED
        return sdk.OpenAI(api_key=key, base_url=self.base_url or OPENAI_URL, max_retries=self.max_retries,
                          timeout=self.timeout_s, http_client=http_client)

    def _create(self, client, request: Request):
        messages = [{"role": "system", "content": request.system}] if request.system is not None else []
        messages += [dict(m) for m in request.messages]
        kwargs = {"model": request.model, "messages": messages}
        body = {}        # sent as is: SDKs before 1.45 have no max_completion_tokens argument
        if self.official:
            body["max_completion_tokens"] = request.max_tokens
        else:
            kwargs["max_tokens"] = request.max_tokens
        if request.temperature is not None:
            kwargs["temperature"] = request.temperature
        if request.top_p is not None:
            kwargs["top_p"] = request.top_p
        if request.stop_sequences:
            kwargs["stop"] = list(request.stop_sequences)
        if request.top_k is not None:
            body["top_k"] = request.top_k
        if body:
            kwargs["extra_body"] = body
        return client.chat.completions.create(**kwargs)

    def _parse(self, completion, request: Request) -> Response:
        if not completion.choices:
            raise LLMRefused(f"the server at {self.endpoint} answered with no choices; nothing was stored")
        choice = completion.choices[0]
        text = choice.message.content or ""
        stop_reason = FINISH_REASONS.get(choice.finish_reason, choice.finish_reason)
        matched = getattr(choice, "stop_reason", None)      # vLLM names the stop string that matched
        stop_sequence = None
        if stop_reason == "end_turn" and isinstance(matched, str) and matched in request.stop_sequences:
            stop_reason, stop_sequence = "stop_sequence", matched
        usage = {}
        if completion.usage is not None:      # some servers send none: the client then estimates it
            usage = {"input_tokens": completion.usage.prompt_tokens,
                     "output_tokens": completion.usage.completion_tokens}
        return Response(text=text, stop_reason=stop_reason, usage=usage, model=completion.model,
                        stop_sequence=stop_sequence)


BACKENDS = {"anthropic": AnthropicBackend, "openai": OpenAIBackend}


def make_backend(provider: str, base_url: str | None = None, **kw) -> _SDKBackend:
    """The live backend for ``provider``, sending to ``base_url`` (None: the provider's own API)."""
    try:
        cls = BACKENDS[provider]
    except KeyError:
        raise ValueError(f"no backend for provider {provider!r}; known: {', '.join(BACKENDS)}") from None
    return cls(base_url=base_url, **kw)


def _detail(e: Exception) -> str:
    body = getattr(e, "body", None)
    if isinstance(body, dict):
        err = body.get("error", body)
        if isinstance(err, dict) and "message" in err:
            return f"{err.get('type', 'error')}: {err['message']}"
    return str(e)
