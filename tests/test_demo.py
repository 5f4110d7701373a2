"""`c2c demo`, README's first command: the recorded Pong run replayed offline, every episode checked."""
from __future__ import annotations

import json
from pathlib import Path

from c2c import cli

ROOT = Path(__file__).resolve().parents[1]


def test_demo_replays_the_recorded_pong_run(capsys, monkeypatch):
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    assert cli.main(["demo", "--quiet"]) == 0
    out = capsys.readouterr().out
    recorded = json.loads((ROOT / "fixtures/runs/pong/run.json").read_text(encoding="utf-8"))
    champion = recorded["programs"][recorded["champion"]["program"]]["source"]
    assert "offline from its cassettes (no API key, no network)" in out
    assert "recorded through c2c's manual backend" in out
    assert "paper: Pong +18" in out and champion in out
    rows = [line.split() for line in out.splitlines() if line[:3].strip().isdigit()]
    shown = [(int(r[0]), int(r[1]), int(r[2])) for r in rows[:len(recorded["episodes"])]]
    assert shown == [(i + 1, e["score"], e["ticks"]) for i, e in enumerate(recorded["episodes"])]
    assert len(shown) == 20
