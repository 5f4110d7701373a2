"""The live backend: the official anthropic SDK.

Retries with exponential backoff on 429, 5xx, connection errors and timeouts
are the SDK's own (``max_retries``); a bad key (401), a forbidden or malformed
request (400/403/404/413/422) is raised at once as a clear error. A backend
only turns a :class:`Request` into a :class:`Response`; storing is not its job.
"""
from __future__ import annotations

import os
import time
import warnings

from c2c.llm.types import Request, Response

DEFAULT_MAX_RETRIES = 4
DEFAULT_TIMEOUT_S = 300.0


class LLMError(Exception):
    """A live call failed; the message says why and what to do."""


class LLMAuthError(LLMError):
    pass


class LLMRefused(LLMError):
    pass


class LLMUnavailable(LLMError):
    pass


class TruncatedReplyWarning(UserWarning):
    pass


class AnthropicBackend:
    name = "anthropic"

    def __init__(self, api_key: str | None = None, base_url: str | None = None,
                 max_retries: int = DEFAULT_MAX_RETRIES, timeout_s: float = DEFAULT_TIMEOUT_S):
        self.api_key = api_key if api_key is not None else os.environ.get("ANTHROPIC_API_KEY")
        self.base_url = base_url
        self.max_retries = max_retries
        self.timeout_s = timeout_s
        self._client = None

    def _sdk(self):
        if self._client is None:
            if not self.api_key:
                raise LLMAuthError(
                    "no API key: set ANTHROPIC_API_KEY to call the model, or use C2C_LLM=replay "
                    "(recorded cassettes) or C2C_LLM=manual (answer prompts by hand)")
            import anthropic
            self._client = anthropic.Anthropic(api_key=self.api_key, base_url=self.base_url,
                                               max_retries=self.max_retries, timeout=self.timeout_s)
        return self._client

    def __call__(self, request: Request) -> tuple[Response, float]:
        """Call the model; return the response and the wall-clock latency in seconds."""
        import anthropic
        client = self._sdk()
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
        start = time.perf_counter()
        try:
            message = client.messages.create(**kwargs)
        except anthropic.AuthenticationError as e:
            raise LLMAuthError(f"the API rejected the key (401): {_detail(e)}. "
                               "Check ANTHROPIC_API_KEY; nothing was retried or stored.") from e
        except anthropic.RateLimitError as e:
            raise LLMUnavailable(f"still rate-limited (429) after {self.max_retries} retries: "
                                 f"{_detail(e)}. Wait and run again; the run resumes from its cassettes.") from e
        except anthropic.InternalServerError as e:
            raise LLMUnavailable(f"the API kept failing ({e.status_code}) after {self.max_retries} "
                                 f"retries: {_detail(e)}. Run again later; recorded work is kept.") from e
        except anthropic.APITimeoutError as e:
            raise LLMUnavailable(f"the call timed out {self.max_retries + 1} times "
                                 f"(timeout {self.timeout_s} s). Run again later.") from e
        except anthropic.APIConnectionError as e:
            raise LLMUnavailable(f"could not reach the API after {self.max_retries} retries: {e}") from e
        except anthropic.APIStatusError as e:
            raise LLMRefused(f"the API refused the request ({e.status_code}): {_detail(e)}. "
                             "It was not retried; fix the request (model name, max_tokens, size).") from e
        latency = time.perf_counter() - start
        text = "".join(getattr(b, "text", "") for b in message.content if getattr(b, "type", "") == "text")
        usage = {"input_tokens": message.usage.input_tokens, "output_tokens": message.usage.output_tokens}
        response = Response(text=text, stop_reason=message.stop_reason, usage=usage, model=message.model)
        if response.truncated:
            warnings.warn(f"the reply was cut off at max_tokens={request.max_tokens} "
                          f"({usage['output_tokens']} tokens); it is stored flagged as truncated",
                          TruncatedReplyWarning, stacklevel=2)
        return response, latency


def _detail(e: Exception) -> str:
    body = getattr(e, "body", None)
    if isinstance(body, dict):
        err = body.get("error", body)
        if isinstance(err, dict) and "message" in err:
            return f"{err.get('type', 'error')}: {err['message']}"
    return str(e)
