"""Discrete champions: the states of a recorded run's champion episode, and its decisions timed on them.

The episode is played in the sandbox with the run's own protocol; the program is
timed in a contained child of its own. ``measure_reactivity`` is what
``c2c results --measure-latency`` stores for every discrete champion.
"""
from __future__ import annotations

from pathlib import Path

from c2c.champions import discrete_runs
from c2c.latency.timing import DEFAULT_REPEATS, DEFAULT_STATES, summarize, time_program


def discrete_champion(run: str | Path, states: int = DEFAULT_STATES) -> dict:
    """The champion of a recorded run and ``states`` states of one episode it plays (in the sandbox).

    The episode uses the run's own protocol (game, env options, reset seed,
    fallback), so it replays the champion's recorded episode.
    """
    from c2c.champions import play_discrete_champion
    from c2c.runs import RunRecord
    rec = RunRecord.load(run)
    p = rec["protocol"]
    source = rec.programs[rec["champion"]["program"]]["source"]
    ep = play_discrete_champion(rec, keep_states=states)
    if ep.stopped:
        raise RuntimeError(f"{rec.path}: the champion's episode was stopped: {ep.stopped['message']}")
    return {"game": p["game"], "run": str(rec.path), "source": source, "states": ep.states,
            "score": ep.score, "ticks": ep.ticks, "conventions": p["env_options"].get("conventions", "c2c")}


def row_name(champion: dict) -> str:
    """The table's name for a discrete champion: its game, and its run's folder when that differs
    (three Flappy runs: ``flappy champion policy(state)``, ``flappy champion policy(state) (run flappy-2)``)."""
    run = Path(champion["run"]).parent.name
    suffix = "" if run == champion["game"] else f" (run {run})"
    return f"{champion['game']} champion policy(state){suffix}"


def time_discrete_champion(run: str | Path, states: int = DEFAULT_STATES,
                           repeats: int = DEFAULT_REPEATS) -> tuple[dict, list[float]]:
    """A run's champion with its states (:func:`discrete_champion`) and its per-state timings."""
    ch = discrete_champion(run, states)
    return ch, time_program(ch["source"], "policy", [[s] for s in ch["states"]], repeats,
                            conventions=ch["conventions"])


def measure_reactivity(runs: Path | None = None, states: int | None = None, repeats: int | None = None) -> dict:
    """Each discrete champion's decision time now, as ``c2c latency`` measures it (contained, per state)."""
    import datetime
    import platform
    from c2c.results import SEARCH_P95_S
    states, repeats = states or DEFAULT_STATES, repeats or DEFAULT_REPEATS
    rows = {}
    for path in discrete_runs(runs):
        ch, per_state = time_discrete_champion(path, states, repeats)
        rows[Path(path).parent.name] = {"game": ch["game"], **summarize(per_state),
                                        "states": len(per_state), "repeats": repeats}
    return {"format": "c2c-reactivity-1", "limit_s": SEARCH_P95_S, "states": states, "repeats": repeats,
            "measured_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "machine": platform.platform(), "command": "c2c results --measure-latency", "runs": rows}
