"""Shared test fixtures: a tiny named-action env, and a loopback server speaking the Messages API."""
from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import gymnasium as gym
import pytest

from c2c.envs.spaces import ActionNames, StateDict


class TinyEnv(gym.Env):
    """A paddle on a line chasing a ball that drifts; 'score' counts ticks spent under the ball.

    Small, deterministic and pure Python: what containment and rollout tests need.
    """

    metadata = {"render_modes": []}

    def __init__(self, length: int = 50):
        self.length = length
        self.action_space = ActionNames(("noop", "left", "right"))
        self.observation_space = StateDict()

    def protocol(self):
        return {"game": "tiny", "max_ticks": self.length}

    def _obs(self):
        return {"player": [[float(self.x), 90.0]], "player_size": [[10, 4]], "player_velocity": [[0.0, 0.0]],
                "ball": [[float(self.bx), 50.0]], "ball_size": [[2, 2]], "ball_velocity": [[self.bdx, 0.0]],
                "score": [self.score], "won": False, "lost": False}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.bx, self.bdx, self.score, self.t = 50, int(self.np_random.integers(10, 90)), 1.0, 0, 0
        return self._obs(), {"tick": 0}

    def step(self, action):
        action = self.action_space.check(action)
        self.x += {"noop": 0, "left": -2, "right": 2}[action]
        self.bx += self.bdx
        if not 0 <= self.bx <= 100:
            self.bdx = -self.bdx
        self.t += 1
        reward = 1 if abs(self.x - self.bx) <= 5 else 0
        self.score += reward
        return self._obs(), reward, False, self.t >= self.length, {"tick": self.t}


@pytest.fixture
def tiny_env():
    return TinyEnv


class MessagesAPI:
    """A loopback HTTP server that answers POST /v1/messages from a script of replies.

    Each scripted item is ``(status, body_dict, headers)``; the last item repeats.
    Every request received is kept (headers and JSON body) for assertions.
    """

    def __init__(self):
        self.script: list[tuple[int, dict, dict]] = []
        self.received: list[dict] = []
        api = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):
                pass

            def do_POST(self):
                length = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                api.received.append({"path": self.path, "body": body,
                                     "headers": {k.lower(): v for k, v in self.headers.items()}})
                i = min(len(api.received) - 1, len(api.script) - 1)
                status, payload, headers = api.script[i]
                data = json.dumps(payload).encode()
                self.send_response(status)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(data)))
                for k, v in headers.items():
                    self.send_header(k, v)
                self.end_headers()
                self.wfile.write(data)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def message_body(text: str, stop_reason: str = "end_turn", model: str = "claude-test-1",
                 input_tokens: int = 11, output_tokens: int = 7) -> dict:
    return {"id": "msg_test", "type": "message", "role": "assistant", "model": model,
            "content": [{"type": "text", "text": text}], "stop_reason": stop_reason,
            "stop_sequence": None, "usage": {"input_tokens": input_tokens, "output_tokens": output_tokens}}


def error_body(kind: str, message: str) -> dict:
    return {"type": "error", "error": {"type": kind, "message": message}}


@pytest.fixture
def messages_api():
    api = MessagesAPI()
    yield api
    api.close()
