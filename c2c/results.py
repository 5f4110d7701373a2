"""Every recorded c2c result beside the paper's published figures.

Read at run time from the fixtures (nothing here is a pasted c2c number):

- each recorded discrete run (``fixtures/runs/*/run.json``): the champion's score
  and length, the calls, tokens and env steps spent before it was found, and the
  run's totals; tokens are flagged when estimated (manual cassettes);
- the Flappy Bird transfer study (``fixtures/transfer/flappy.json``);
- each stored continuous champion: its test median return, displacement, speed
  and the env steps its fit used;
- for each run, the model asked beside the one that answered (from the run's
  exchanges, else its cassettes' provenance: ``answered_by`` for a manual
  answer, the API's model for a recording; "unknown (manual)" for manual
  cassettes stored before ``answered_by`` was kept).

The paper's figures (reference-facts sections 1, 3, 4) are constants below and
are always labelled ``paper``. ``reevaluate=True`` plays every champion again
from its stored program (discrete: one sandboxed episode with the run's own
protocol; continuous: its test seeds) and shows the fresh figure next to the
recorded one.

    c2c results [--reevaluate] [--json FILE]
"""
from __future__ import annotations

import json
from pathlib import Path

from c2c import paths
from c2c.texttable import format_table, note

FIXTURES = paths.fixtures()
ROOT = FIXTURES.parent                   # stored run paths ("fixtures/runs/pong") are relative to it
RUNS = FIXTURES / "runs"
CONTINUOUS = FIXTURES / "continuous"
TRANSFER = FIXTURES / "transfer" / "flappy.json"
BASELINES = FIXTURES / "baselines"
REACTIVITY = FIXTURES / "latency" / "champions.json"
FORMAT = "c2c-results-1"
SEARCH_P95_S = 1e-3        # a champion whose p95 decision time is over this is marked "searches"

# --- the paper's figures (reference-facts sections 1, 3 and 4) -------------------------------
ATARI_COLUMNS = ("paper c2c", "PPO@100k", "PPO@20M", "ReAct", "WorldCoder", "random")
PAPER_ATARI = {            # median best score of 3 runs
    "pong": (18, -21, 21, -17, -19, -21),
    "spaceinvaders": (490, 105, 115, 105, 310, 42),
    "asterix": (3100, 150, 1200, 750, 600, 175),
    "breakout": (19, 1, 21, 3, 2, 1),
    "fishingderby": (31, -99, -95, 15, -60, -96),
    "freeway": (22, 21, 24, 19, 0, 0),
}
PAPER_EFFORT = {           # how the paper's champion was found
    "pong": {"score": 18, "calls": 7, "tokens": 27_000, "env_steps_before": 25_312,
             "text": "champion after 7 calls, 27k tokens, 25,312 env steps"},
    "flappy": {"score": 311, "calls": 20, "tokens": 96_000, "env_steps_before": 21_419,
               "text": "survives the 20,000-tick cap (score 311) after 21,419 env steps, 20 calls, 96k tokens; "
                       "ReAct scores 5, WorldCoder 1; PPO needs ~2 M steps"},
}
PAPER_SIX_GAMES = "six Atari games: 120 calls, 487k tokens"
PAPER_TRANSFER = {
    "heavy": "all 3 survive unchanged", "drag": "all 3 survive unchanged",
    "shift": "all 3 survive unchanged", "narrow": "all 3 survive unchanged",
    "inverted": "22 -> 27, never recovered",
}
PAPER_TRANSFER_SUMMARY = ("paper: where a champion fails, refitting restored full survival in 3 of 5 cells and "
                          "improved the other 2; inverted is never recovered (22 -> 27 ticks)")
PAPER_MUJOCO = {           # median return
    "hopper": 1155.40, "halfcheetah": 3958.95, "walker2d": 1388.54, "swimmer": 320.53, "humanoid": 472.92,
    "ant": 1003.93, "humanoidstandup": 127370.0, "invertedpendulum": 1000.00,
    "inverteddoublependulum": 9358.85, "reacher": -9.24,
}
PAPER_MUJOCO_STEPS = {"halfcheetah": 1_450_000, "hopper": 1_150_000, "walker2d": 930_000, "ant": 1_380_000}
PAPER_HALFCHEETAH = "212.55 m, 4.25 m/s"
LOCOMOTION = ("halfcheetah", "hopper", "walker2d", "swimmer", "ant", "humanoid")   # where displacement means travel


# ----------------------------------------------------------------------------- discrete runs


def discrete_row(path: str | Path, reevaluate: bool = False) -> dict:
    """The figures of one recorded discrete run (and a fresh replay of its champion if asked)."""
    from c2c.runs import RunRecord
    rec = RunRecord.load(path)
    game, ch, t = rec["protocol"]["game"], rec["champion"], rec.totals
    row = {"game": game, "name": rec.path.parent.name, "run": str(rec.path), "sample": rec["protocol"].get("sample", 0),
           "status": rec["status"], "episodes": len(rec.episodes),
           "total_calls": t["calls"], "total_tokens": t["input_tokens"] + t["output_tokens"],
           "total_env_steps": t["env_steps"], "tokens_estimated": bool(t["tokens_estimated"]),
           "champion": None, "fresh": None, "paper": PAPER_EFFORT.get(game), "paper_atari": PAPER_ATARI.get(game),
           **models(rec)}
    if ch:
        before = rec["exchanges"][:ch["calls"]]
        row["champion"] = {"episode": ch["episode"] + 1, "score": ch["score"], "ticks": ch["ticks"],
                           "fallbacks": ch["fallbacks"], "calls": ch["calls"],
                           "tokens": sum(e["input_tokens"] + e["output_tokens"] for e in before),
                           "tokens_estimated": any(e["usage_estimated"] for e in before),
                           "env_steps_before": ch["env_steps_before"]}
        if reevaluate:
            row["fresh"] = replay_champion(rec)
    return row


def models(rec, store=None) -> dict:
    """The model a run asked for and who answered its calls: {"model": ..., "answered_by": {name: calls}}."""
    from c2c.llm import CassetteError, CassetteStore
    from c2c.runs import answered_by
    store = store if store is not None else CassetteStore()
    asked: dict[str, int] = {}
    answered: dict[str, int] = {}
    for e in rec["exchanges"]:
        name = e.get("answered_by")
        model = e.get("model")
        if name is None or model is None:
            try:
                c = store.get(e["key"])
            except CassetteError:
                c = None
            if c is not None:
                name, model = name or answered_by(c), model or c.request.model
            else:
                name = name or ("unknown (manual)" if e.get("source") == "manual" else "unknown (no cassette)")
        model = model or rec["protocol"].get("model") or "?"
        asked[model] = asked.get(model, 0) + 1
        answered[name] = answered.get(name, 0) + 1
    if not asked and rec["protocol"].get("model"):
        asked[rec["protocol"]["model"]] = 0
    return {"model": ", ".join(asked) or "?", "answered_by": answered}


def _answered(counts: dict) -> str:
    if not counts:
        return "- (no calls)"
    if len(counts) == 1:
        return next(iter(counts))
    return ", ".join(f"{name} ({n} calls)" for name, n in counts.items())


def replay_champion(rec) -> dict:
    """One episode of the run's champion, played again (:func:`c2c.champions.play_discrete_champion`)."""
    from c2c.champions import play_discrete_champion
    ep = play_discrete_champion(rec)
    return {"score": ep.score, "ticks": ep.ticks, "fallbacks": ep.fallbacks,
            "stopped": (ep.stopped or {}).get("message")}


def discrete_paths(root: Path = RUNS) -> list[Path]:
    from c2c.runs import RunRecord, RunRecordError
    out = []
    for path in sorted(root.glob("*/run.json")):
        try:
            if RunRecord.load(path)["kind"] == "discrete":
                out.append(path)
        except RunRecordError:
            continue
    return out


# ----------------------------------------------------------------------------- transfer


def transfer_rows(path: Path = TRANSFER, runs: Path | None = RUNS) -> dict | None:
    """The transfer study: per studied champion, one row per variant with every refit method side by side."""
    if not path.is_file():
        return None
    from c2c import transfer as _transfer
    data = json.loads(path.read_text(encoding="utf-8"))
    out = []
    for ch in _transfer.champions(data):
        methods = list(ch["studies"])
        first = ch["studies"][methods[0]]
        rows = []
        for v in [r["variant"] for r in first["rows"]]:
            row = {"variant": v, "paper": PAPER_TRANSFER.get(v)}
            for m in methods:
                r = next(r for r in ch["studies"][m]["rows"] if r["variant"] == v)
                row["zero_shot"] = r["zero_shot"]
                row[m] = {"refit": r["refit"], "env_steps": r["env_steps"], "moved": r.get("moved", [])}
            rows.append(row)
        out.append({"from": ch["from"], "name": Path(ch["from"]).parent.name if ch["from"].endswith(".json")
                    else Path(ch["from"]).name, "methods": methods, "cap": first["cap"], "rows": rows,
                    "is_current_champion": _is_champion(ch, runs)})
    return {"file": str(path), "command": data.get("command"), "cap": out[0]["cap"] if out else None,
            "methods": out[0]["methods"] if out else [], "champions": out}


def _is_champion(ch: dict, runs: Path | None) -> bool | None:
    """Whether the studied program is still the champion of the run it came from (None: not from a run)."""
    run = Path(ch["from"])
    if runs is None or not (run.is_dir() or run.suffix == ".json"):
        return None
    path = run if run.is_absolute() else ROOT / run
    if path.is_dir():
        path = path / "run.json"
    if not path.is_file():
        return None
    from c2c.runs import RunRecord
    rec = RunRecord.load(path)
    return bool(rec["champion"]) and rec.programs[rec["champion"]["program"]]["source"] == ch["source"]


# ----------------------------------------------------------------------------- continuous


def continuous_row(path: str | Path, reevaluate: bool = False) -> dict:
    from c2c.continuous import load_champion
    ch = load_champion(path)
    test = ch.get("test") or {}
    row = {"task": ch["task"], "file": str(path), "features": ch["features"], "label": ch.get("label", ""),
           "test_median": test.get("median_return"), "test_seeds": len(test.get("seeds", [])),
           "displacement": test.get("median_displacement") if ch["task"] in LOCOMOTION else None,
           "velocity": test.get("median_velocity") if ch["task"] in LOCOMOTION else None,
           "fit_env_steps": ch.get("fit_env_steps"), "run_env_steps": ch.get("run_env_steps"),
           "fresh": None}
    run = next((r for r in (Path(ch["run"]), ROOT / ch["run"]) if r.is_file()), None) if ch.get("run") else None
    if run is not None:                      # the run that synthesized the map: who answered it
        from c2c.runs import RunRecord, RunRecordError
        try:
            rec = RunRecord.load(run)
            row.update(models(rec), run=str(run))
            # runs made before the prompt option existed used the informative prompt; a baseline
            # carries its run's prompt too, so the rows of one run can be told from another's
            row["prompt"] = rec["protocol"].get("prompt", "informative")
        except RunRecordError:
            pass
    if ch["features"] == "feature_map":      # the paper's figures are for its LLM feature maps
        row.update(paper=PAPER_MUJOCO.get(ch["task"]), paper_env_steps=PAPER_MUJOCO_STEPS.get(ch["task"]))
    else:
        row.update(paper=None, paper_env_steps=None)
    if reevaluate and test.get("seeds"):
        from c2c.continuous import evaluate_champion
        fresh = evaluate_champion(ch, test["seeds"])
        row["fresh"] = {"test_median": fresh["median_return"], "displacement": fresh.get("median_displacement")}
    return row


# ----------------------------------------------------------------------------- everything


def atari_baselines(root: Path = BASELINES) -> dict:
    """Per Atari game, the baselines measured here: {game: {"random": {...}, "ppo_100k": {...}}}.

    Each holds ``score`` (median over its seeds), ``env_steps`` (spent training it: 0
    for random), its seeds, scores and the command that measured it (``c2c baseline``).
    """
    from c2c import baselines
    out = {}
    for game in PAPER_ATARI:
        stored = baselines.load(game, root)
        out[game] = {name: {k: b.get(k) for k in ("score", "env_steps", "scores", "seeds", "train_s", "command")}
                     for name, b in stored.items()}
    return out


def stored_reactivity(path: Path = REACTIVITY) -> dict | None:
    if not Path(path).is_file():
        return None
    return json.loads(Path(path).read_text(encoding="utf-8"))


def collect(reevaluate: bool = False, *, runs: Path = RUNS, continuous: Path = CONTINUOUS,
            transfer: Path = TRANSFER, baselines: Path = BASELINES, reactivity: dict | None = None) -> dict:
    from c2c.champions import continuous_champions
    discrete = [discrete_row(p, reevaluate) for p in discrete_paths(runs)]
    if reactivity is None:
        reactivity = stored_reactivity()
    for r in discrete:
        timing = (reactivity or {}).get("runs", {}).get(r["name"])
        if r["champion"] and timing:
            r["champion"]["decision"] = {"median_s": timing["median_s"], "p95_s": timing["p95_s"],
                                         "searches": timing["p95_s"] > SEARCH_P95_S}
    return {"format": FORMAT, "reevaluated": reevaluate, "discrete": discrete,
            "baselines": atari_baselines(baselines),
            "reactivity": None if reactivity is None else {k: v for k, v in reactivity.items() if k != "runs"},
            "transfer": transfer_rows(transfer, runs),
            "continuous": [continuous_row(p, reevaluate) for p in continuous_champions(continuous, runs)]}


def _n(x, fmt: str = ",") -> str:
    return "-" if x is None else format(x, fmt)


def discrete_table(result: dict) -> str:
    fresh = result["reevaluated"]
    header = ["run", "", "score", "ticks", "calls", "tokens", "env steps"] + (["fresh score", "fresh ticks"]
                                                                            if fresh else [])
    rows, totals, papers = [], [], []
    for r in result["discrete"]:
        c = r["champion"]
        est = "*" if c and c["tokens_estimated"] else ""
        if c:
            row = [r["name"], "c2c", c["score"], c["ticks"], c["calls"], _n(c["tokens"]) + est,
                   _n(c["env_steps_before"])]
        else:
            row = [r["name"], "c2c", "-", "-", "-", "-", "-"]
        if fresh:
            f = r["fresh"] or {}
            row += [_n(f.get("score"), ""), _n(f.get("ticks"), "")]
        rows.append(row)
        totals.append(f"{r['name']}: {r['status']}, {r['episodes']} episodes, {r['total_calls']} calls, "
                      f"{r['total_tokens']:,}{'*' if r['tokens_estimated'] else ''} tokens, "
                      f"{r['total_env_steps']:,} env steps")
        p = r["paper"] if r["sample"] == 0 else None     # the paper's line once, under the first run
        if p:
            rows.append(["", "paper", p["score"], "", p["calls"], f"{p['tokens']:,}", f"{p['env_steps_before']:,}"])
            papers.append(f"{r['game']}: {p['text']}")
    lines = ["Discrete runs: the champion and what it cost (c2c = recorded here; paper = published)"]
    lines += format_table(header, rows, "<<" + ">" * (len(header) - 2))
    lines += note("score, ticks: the champion's episode; calls, tokens, env steps: spent up to and including "
                  "the champion's call, env steps before its episode")
    if any(r["tokens_estimated"] for r in result["discrete"]):
        lines.append("* estimated token counts (manual cassettes, not API usage)")
    lines.append("each run in all:")
    for t in totals:
        lines += note(t, "  ")
    lines.append(f"paper: {PAPER_SIX_GAMES}")
    for t in papers:
        lines += note(t, "  ")
    return "\n".join(lines)


def _ms(s: float | None) -> str:
    return "-" if s is None else f"{s * 1e3:.3f}"


def atari_table(result: dict) -> str:
    runs = {r["game"]: r for r in result["discrete"] if r["champion"] and r["sample"] == 0}
    measured = result.get("baselines") or {}
    here, paper = [], []
    for game, values in PAPER_ATARI.items():
        r = runs.get(game)
        c = r["champion"] if r else None
        d = (c or {}).get("decision") or {}
        b = measured.get(game, {})
        here.append([game, _n(c["score"] if c else None, ""), _n(b.get("random", {}).get("score"), ""),
                     _n(b.get("ppo_100k", {}).get("score"), ""), _ms(d.get("median_s")), _ms(d.get("p95_s")),
                     "searches" if d.get("searches") else ""])
        paper.append([game, *(f"{v:,}" for v in values)])
    lines = note("Atari scores measured here: the recorded champion (c2c), the baselines (c2c baseline), and "
                 "each champion's decision time")
    lines += format_table(["game", "c2c", "random", "PPO@100k", "ms/decision", "p95 ms", ""], here, "<>>>>><")
    lines += note("random: uniform random actions, median of 10 seeds; PPO@100k: SB3 PPO CnnPolicy on 4x84x84 "
                  "frames, 100k env steps, CPU, median of 10 seeds; both on c2c's episode rules")
    rx = result.get("reactivity")
    if rx:
        lines += note(f"decision time: median and p95 per state of the champion's own episode, contained "
                      f"({rx['command']}, {rx['measured_at']}); 'searches': p95 over "
                      f"{SEARCH_P95_S * 1e3:g} ms, a sign of search or lookahead, which the paper's rule forbids")
    else:
        lines.append("decision time: not measured (c2c results --measure-latency)")
    lines += ["", "The paper's Atari table (its columns)"]
    lines += format_table(["game", *ATARI_COLUMNS], paper)
    return "\n".join(lines)


def transfer_table(result: dict) -> str:
    t = result["transfer"]
    if t is None:
        return "Flappy transfer: no stored study (fixtures/transfer/flappy.json is absent)"
    chs, first = t["champions"], t["methods"][0]
    rows, others = [], []
    for i, variant in enumerate(r["variant"] for r in chs[0]["rows"]):
        cells = []
        for c in chs:
            r = c["rows"][i]
            cell = f"{r['zero_shot']:>5}"
            if r[first]["refit"] is not None:
                cell += f" -> {r[first]['refit']:>5} ({r[first]['env_steps']:,})"
            cells.append(cell)
            others += [f"{c['name']} {variant}: {m} {r[m]['refit']} ({r[m]['env_steps']:,} env steps)"
                       for m in c["methods"][1:] if r[m]["refit"] is not None]
        rows.append([variant, *cells, chs[0]["rows"][i]["paper"] or "-"])
    lines = note(f"Flappy Bird transfer: ticks survived (cap {t['cap']:,}) by {len(chs)} champion(s): zero-shot, "
                 f"and where it fails '-> {first} refit (env steps)'")
    lines += format_table(["variant", *(c["name"] for c in chs), "paper"], rows, "<" + "<" * len(chs) + "<")
    if others:
        lines += note("other refits: " + "; ".join(others))
    lines += note(PAPER_TRANSFER_SUMMARY)
    stale = [c["name"] for c in chs if c["is_current_champion"] is False]
    if stale:
        lines += note(f"note: the studied program of {', '.join(stale)} is no longer its run's champion "
                      f"(re-run: {t['command']})")
    return "\n".join(lines)


def continuous_table(result: dict) -> str:
    rows = result["continuous"]
    if not rows:
        return "Continuous control: no stored champion"
    fresh = result["reevaluated"]
    def label(r: dict) -> str:
        prompt = r.get("prompt")
        return r["label"] + (f" [{prompt} prompt]" if prompt and prompt != "paper" else "")
    labelled = any(label(r) for r in rows)
    header = ["task", "features", "return", "displ. m", "fit env steps", "paper", "paper steps"] + (
        ["fresh"] if fresh else []) + (["label"] if labelled else [])
    table_rows = []
    for r in rows:
        row = [r["task"], r["features"], _n(r["test_median"], ",.2f"), _n(r["displacement"], ",.2f"),
               _n(r["fit_env_steps"]), _n(r["paper"], ",.2f"), _n(r["paper_env_steps"])]
        if fresh:
            row.append(_n((r["fresh"] or {}).get("test_median"), ",.2f"))
        if labelled:
            row.append(label(r))
        table_rows.append(row)
    lines = ["Continuous control: stored champions (test median return) beside the paper's"]
    lines += format_table(header, table_rows, "<<" + ">" * (len(header) - 2 - labelled) + "<" * labelled)
    if any(r["task"] == "halfcheetah" for r in rows):
        lines.append(f"paper HalfCheetah: {PAPER_MUJOCO['halfcheetah']:,.2f} ({PAPER_HALFCHEETAH})")
    return "\n".join(lines)


def models_table(result: dict) -> str:
    """Each run's model beside who answered its calls, so no run is compared without knowing it."""
    rows, seen, answerers = [], set(), []
    for r in result["discrete"] + result["continuous"]:
        if "answered_by" not in r or r.get("run") in seen:
            continue
        seen.add(r.get("run"))
        run = Path(r["run"])
        shown = run.relative_to(ROOT) if run.is_absolute() and run.is_relative_to(ROOT) else run
        who = _answered(r["answered_by"])
        if who not in answerers:
            answerers.append(who)
        rows.append([str(shown.parent.name if shown.name == "run.json" else shown.name), r["model"],
                     f"[{answerers.index(who) + 1}]"])
    lines = ["Who answered: the model each run asked for, beside the one that wrote its replies"]
    lines += format_table(["run", "model asked", "answered by"], rows, "<<<")
    for k, who in enumerate(answerers, 1):
        lines += note(f"[{k}] {who}")
    lines += note("unknown (manual): answered through the manual backend before c2c kept who answered "
                  "(README, 'About the shipped cassettes'); each run's record is fixtures/runs/<run>/run.json")
    return "\n".join(lines)


def table(result: dict) -> str:
    return "\n\n".join([discrete_table(result), atari_table(result), transfer_table(result),
                        continuous_table(result), models_table(result)])
