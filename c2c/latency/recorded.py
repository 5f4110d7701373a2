"""The rows not timed here: the LLM call's latency recorded in API cassettes, and the paper's figures.

Manual cassettes record no latency; the paper's 1.29 s is then shown, labelled
as the paper's.
"""
from __future__ import annotations

from pathlib import Path

from c2c import paths
from c2c.latency.timing import summarize

CASSETTES = paths.cassettes()

# Published figures (reference-facts section 5), in seconds.
PAPER = (
    ("paper: c2c controller (Apple M4 Max)", 11.4e-6),
    ("paper: PPO policy", 76.5e-6),
    ("paper: WorldCoder planning, per action", 46e-3),
)
PAPER_LLM_S = 1.29


def llm_rows(cassettes: Path = CASSETTES) -> list[dict]:
    """The recorded latency of API cassettes (if any), then the paper's figure, labelled as the paper's."""
    from c2c.llm import CassetteStore
    latencies = []
    if cassettes.is_dir():
        for c in CassetteStore(cassettes):
            if c.provenance.get("source") == "anthropic" and c.provenance.get("latency_s") is not None:
                latencies.append(float(c.provenance["latency_s"]))
    rows = []
    if latencies:
        rows.append({"name": f"LLM call (recorded API cassettes, {len(latencies)} calls)", "kind": "llm",
                     "source": "recorded", "states": len(latencies), "repeats": 1,
                     **summarize([s * 1e9 for s in latencies]), "note": "provenance latency_s of each call"})
    why = ("published, for comparison" if latencies else
           "the paper's figure: no cassette here was recorded from the API (manual cassettes have no latency)")
    rows.append({"name": "paper: LLM call (ReAct)", "kind": "llm", "source": "paper", "states": 0, "repeats": 0,
                 "median_s": PAPER_LLM_S, "p5_s": None, "p95_s": None, "note": why})
    return rows


def paper_rows() -> list[dict]:
    return [{"name": name, "kind": "paper", "source": "paper", "states": 0, "repeats": 0, "median_s": s,
             "p5_s": None, "p95_s": None, "note": "published (reference-facts section 5)"} for name, s in PAPER]
