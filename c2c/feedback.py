"""What the model is shown about an episode: the summary, the errors, and the transition table.

Per reference-facts section 4: the return and length; the exact errors and how
often the fallback was used; a note when the episode regressed against the
champion; and a table of the last 40 transitions, with the state columns that
changed most, the action, the score, and DIED / WON / CONTACT notes.
"""
from __future__ import annotations

import json
from typing import Mapping

from c2c.envs import CAP_WORDS
from c2c.rollout import Episode
from c2c.schema import META_KEYS, objects, split_key

TABLE_COLUMNS = 8          # state columns shown, the most changing first
RAW_STATE_CHARS = 1500     # the raw state in the prompt is abridged to about this


def flatten(state: dict) -> dict[str, float]:
    """One scalar column per entity field: ``ball.x``, ``ball.dy``, ``pipe[2].y``, ``bird.h`` ..."""
    out: dict[str, float] = {}
    for key, value in state.items():
        if key in META_KEYS or not isinstance(value, list):
            continue
        category, field = split_key(key)
        parts = {None: ("x", "y"), "size": ("w", "h"), "velocity": ("dx", "dy"), "orientation": ("orientation",)}[field]
        many = len(state.get(category, value)) > 1
        for i, entry in enumerate(value):
            name = f"{category}[{i}]" if many else category
            values = entry if isinstance(entry, list) else [entry]
            for part, v in zip(parts, values):
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    out[f"{name}.{part}"] = v
    return out


def most_changing(rows: list[dict], k: int = TABLE_COLUMNS) -> list[str]:
    """The ``k`` columns whose value changes most often across ``rows`` (ties: larger range first)."""
    flat = [flatten(r["state"]) for r in rows]
    names = []
    for f in flat:
        for n in f:
            if n not in names:
                names.append(n)

    def rank(n):
        vals = [f.get(n) for f in flat]
        changes = sum(1 for a, b in zip(vals, vals[1:]) if a != b)
        present = [v for v in vals if v is not None]
        spread = (max(present) - min(present)) if present else 0
        return (-changes, -spread)

    return sorted((n for n in names if rank(n)[0] < 0), key=rank)[:k] or names[:k]


def notes(row: dict, player: str | None, ignore: tuple[str, ...] = ()) -> str:
    """DIED / WON / ENDED at the end, REWARD on a non-zero reward, CONTACT when the player touches something."""
    out = []
    if row.get("lost"):
        out.append("DIED")
    elif row.get("won"):
        out.append("WON")
    elif row.get("terminated"):
        out.append("ENDED")
    if row.get("reward"):
        out.append(f"REWARD {row['reward']:+g}")
    if player:
        objs = objects(row["state"])
        me = objs.get(player)
        if me is not None:
            hits = sorted({o.category for o in objs if o.category != player and o.category not in ignore
                           and me.touches(o)})
            if hits:
                out.append("CONTACT " + ",".join(hits))
    return " ".join(out)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.1f}"
    return str(v)


def transition_table(rows: list[dict], player: str | None, ignore: tuple[str, ...] = ()) -> str:
    if not rows:
        return "(no transitions)"
    cols = most_changing(rows)
    header = ["tick", *cols, "action", "score", "notes"]
    lines = [" | ".join(header)]
    for r in rows:
        f = flatten(r["state"])
        lines.append(" | ".join([str(r["tick"]), *(_fmt(f.get(c)) for c in cols), r["action"], _fmt(r["score"]),
                                 notes(r, player, ignore)]))
    return "\n".join(lines)


def episode_feedback(ep: Episode, *, number: int, champion: dict | None, player: str | None,
                     ignore: tuple[str, ...] = (), failure: str | None = None,
                     end_words: Mapping[str, str] = CAP_WORDS) -> str:
    """The OBSERVED TRANSITIONS section written after episode ``number`` (1-based).

    ``end_words`` tells the env's end reasons (``ep.end``) in words: the game's
    ``GameFacts.end_words``.
    """
    lines = []
    if failure:
        lines.append(f"NOTE: your previous reply could not be used: {failure}\n"
                     "The CURRENT CONTROLLER shown above (the last one that loaded) played this episode instead.")
    end = end_words.get(ep.end) or ("reached the episode cap" if ep.truncated else
                                    "won" if ep.won else "lost" if ep.lost else
                                    "ended" if ep.terminated else "stopped")
    lines.append(f"Episode {number}: score {_fmt(ep.score)}, return {_fmt(ep.total_return)}, "
                 f"{ep.ticks} ticks, {end}.")
    if ep.stopped:
        lines.append(f"The runner stopped the episode: {ep.stopped['message']}.")
    if ep.errors:
        lines.append(f"The fallback action was played {ep.fallbacks} times out of {ep.ticks} ticks because of:")
        for e in ep.errors:
            lines.append(f"- {e['message']}  (first at tick {e['first_tick']}, {e['count']} times)")
    else:
        lines.append("No errors: every tick your policy returned a valid action.")
    if champion is not None and champion["episode"] != number - 1:
        best = champion["score"]
        worse = best is not None and (ep.score is None
                                      or (ep.score, ep.ticks or 0) < (best, champion["ticks"] or 0))
        if worse:
            lines.append(f"REGRESSION: this is worse than the best controller so far (episode "
                         f"{champion['episode'] + 1}: score {_fmt(best)}, {champion['ticks']} ticks).")
    rows = ep.last
    lines.append(f"\nThe last {len(rows)} transitions before the episode ended "
                 "(state columns that changed most; the action your policy chose; score after the step):")
    lines.append(transition_table(rows, player, ignore))
    return "\n".join(lines)


def abridge_state(state: dict, limit: int = RAW_STATE_CHARS) -> str:
    """The state as JSON, cut to about ``limit`` characters by dropping trailing instances."""
    text = json.dumps(state, separators=(", ", ": "))
    if len(text) <= limit:
        return text
    keep = max(len(v) for v in state.values() if isinstance(v, list))
    while keep > 1:
        keep -= 1
        short, dropped = {}, 0
        for k, v in state.items():
            if isinstance(v, list) and len(v) > keep:
                short[k] = v[:keep]
                dropped += len(v) - keep
            else:
                short[k] = v
        text = json.dumps(short, separators=(", ", ": "))
        if len(text) <= limit:
            return text + f"\n(abridged: {dropped} more instances not shown; lists are longer in play)"
    return text[:limit] + " ... (abridged)"
