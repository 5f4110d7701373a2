"""Term labels read from a feature map's source, never by running it."""
from __future__ import annotations

import json
from pathlib import Path

from c2c.maps import term_labels

ROOT = Path(__file__).resolve().parents[1]

NUMBERED_FROM_ONE = '''
def terms(state, t):
    x = state["rootz"][0]
    out = [
        1.0,               # 1 constant bias
        x,                 # 2: height
        x * x,
    ]
    return out
'''


def test_comments_name_the_terms_whatever_their_numbering():
    assert term_labels(NUMBERED_FROM_ONE, 3) == ["0: constant bias", "1: height", "2: x * x"]


def test_without_a_list_of_m_terms_labels_are_indices():
    assert term_labels(NUMBERED_FROM_ONE, 5) == [f"term {i}" for i in range(5)]
    assert term_labels(None, 2) == ["term 0", "term 1"]
    assert term_labels("def terms(:", 2) == ["term 0", "term 1"]


def test_every_shipped_champion_gets_one_label_per_term():
    for path in sorted((ROOT / "fixtures" / "runs").glob("*/champion.json")):
        champion = json.loads(path.read_text())
        labels = term_labels(champion["source"], champion["terms"])
        assert len(labels) == champion["terms"]
        assert [label.split(":")[0] for label in labels if ":" in label] == [
            str(i) for i, label in enumerate(labels) if ":" in label]
