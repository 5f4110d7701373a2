"""Decision latency: how long one ``policy(state)`` takes, beside a PPO network and an LLM call.

The protocol of the paper (reference-facts section 5): play one episode of the
champion and keep ``states`` (300) of the states it visits, evenly spread; time
``policy(state)`` on each of them ``repeats`` (5) times with ``perf_counter_ns``,
take the median per state, then the median and the 5th/95th percentiles across
states. The object API is included: a champion builds ``objects(state)`` itself.

Rows measured side by side, in one process:

- every recorded discrete champion (``fixtures/runs/*/run.json``): the episode
  that yields the states is played in the sandbox, and the program is timed on
  them in a contained child of its own (:func:`timed_contained`): LLM-written
  code never runs in this process;
- every stored continuous champion (``clip(W @ normalize(phi(o, t)))``, or the
  raw-observation linear baseline) on the states of one test episode;
- Stable-Baselines3 PPO policies with UNTRAINED weights (the forward pass costs
  the same): ``CnnPolicy.predict`` on a 4x84x84 uint8 Atari frame stack and
  ``MlpPolicy.predict`` on the MuJoCo states above, torch on the CPU with
  ``torch.set_num_threads(1)``, so that every row is one single-threaded decision;
- the LLM call: the latency recorded in API cassettes (provenance ``anthropic``);
  manual cassettes record none, and then the paper's 1.29 s is shown, labelled
  as the paper's;
- with ``--python PATH`` (repeatable): the pure-Python part again, timed the same
  way under another CPython on the same states (its own contained children): each discrete
  champion's ``policy(state)`` and each feature map's ``phi(o, t)`` (that child
  imports only the standard library and c2c's stdlib-only modules, so numpy need
  not be installed for that interpreter). How CPython itself was built (PGO/LTO
  or not) changes pure-Python timings by 1.5x or more; these rows show it.

Importing this module needs only the standard library (numpy is imported where it is used).

    c2c latency [--states 300] [--repeats 5] [--python PATH ...] [--json latency.json]
"""
from __future__ import annotations

import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from c2c import paths
from c2c.champions import continuous_champions, discrete_runs

DEFAULT_STATES = 300
DEFAULT_REPEATS = 5
FORMAT = "c2c-latency-1"
ROOT = Path(__file__).resolve().parents[2]          # where the c2c package is imported from
RUNS = paths.fixtures() / "runs"
CONTINUOUS = paths.fixtures() / "continuous"
CASSETTES = paths.cassettes()
ATARI_FRAMES = (4, 84, 84)            # the Atari preprocessing stack PPO sees
ATARI_ACTIONS = 6                     # Pong's full ALE action set
FRAME_SEED = 0

# Published figures (reference-facts section 5), in seconds.
PAPER = (
    ("paper: c2c controller (Apple M4 Max)", 11.4e-6),
    ("paper: PPO policy", 76.5e-6),
    ("paper: WorldCoder planning, per action", 46e-3),
)
PAPER_LLM_S = 1.29

CNN = "PPO CnnPolicy predict (4x84x84 frames, untrained)"
MLP = "PPO MlpPolicy predict (MuJoCo observation, untrained)"


# ----------------------------------------------------------------------------- the measurement


def time_per_state(policy: Callable[[Any], Any], states: Sequence[Any], repeats: int = DEFAULT_REPEATS,
                   clock: Callable[[], int] = time.perf_counter_ns) -> list[float]:
    """The median of ``repeats`` timings of ``policy(state)`` for each state, in nanoseconds."""
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    medians = []
    for state in states:
        times = []
        for _ in range(repeats):
            t0 = clock()
            policy(state)
            times.append(clock() - t0)
        medians.append(statistics.median(times))
    return medians


def summarize(per_state_ns: Sequence[float]) -> dict:
    """Median, 5th and 95th percentile (linear interpolation) across states, in seconds."""
    import numpy as np
    if not per_state_ns:
        raise ValueError("no states were timed")
    x = np.asarray(per_state_ns, dtype=np.float64) / 1e9
    return {"median_s": float(np.median(x)), "p5_s": float(np.percentile(x, 5)),
            "p95_s": float(np.percentile(x, 95))}


def measure(name: str, policy: Callable[[Any], Any], states: Sequence[Any], repeats: int = DEFAULT_REPEATS,
            *, kind: str = "controller", note: str = "", clock: Callable[[], int] = time.perf_counter_ns) -> dict:
    """One measured row of the table, timed here (trusted code only: PPO networks)."""
    return row(name, time_per_state(policy, states, repeats, clock), repeats, kind=kind, note=note)


def row(name: str, per_state_ns: Sequence[float], repeats: int, *, kind: str = "controller", note: str = "") -> dict:
    """One measured row from its per-state medians."""
    return {"name": name, "kind": kind, "source": "measured", "states": len(per_state_ns), "repeats": repeats,
            **summarize(per_state_ns), "note": note}


def skipped(name: str, kind: str, why: str) -> dict:
    return {"name": name, "kind": kind, "source": "skipped", "states": 0, "repeats": 0,
            "median_s": None, "p5_s": None, "p95_s": None, "note": why}


# ----------------------------------------------------------------------------- discrete champions


def discrete_champion(run: str | Path, states: int = DEFAULT_STATES) -> dict:
    """The champion of a recorded run and ``states`` states of one episode it plays (in the sandbox).

    The episode uses the run's own protocol (game, env options, reset seed,
    fallback), so it replays the champion's recorded episode.
    """
    from c2c import sandbox
    from c2c.discrete import episode_cap
    from c2c.envs import make
    from c2c.rollout import play_contained
    from c2c.runs import RunRecord
    rec = RunRecord.load(run)
    p = rec["protocol"]
    source = rec.programs[rec["champion"]["program"]]["source"]
    env = make(p["game"], **p["env_options"])
    limits = sandbox.Limits.for_cap(episode_cap(env))
    ep = play_contained(source, lambda: env, seed=p["seed"], fallback=p["fallback"], limits=limits,
                        keep_states=states)
    if ep["stopped"]:
        raise RuntimeError(f"{rec.path}: the champion's episode was stopped: {ep['stopped']['message']}")
    return {"game": p["game"], "run": str(rec.path), "source": source, "states": ep["states"],
            "score": ep["score"], "ticks": ep["ticks"], "conventions": p["env_options"].get("conventions", "c2c")}


def time_discrete_champion(run: str | Path, states: int = DEFAULT_STATES,
                           repeats: int = DEFAULT_REPEATS) -> tuple[dict, list[float]]:
    """A run's champion with its states (:func:`discrete_champion`) and its per-state timings."""
    ch = discrete_champion(run, states)
    return ch, time_program(ch["source"], "policy", [[s] for s in ch["states"]], repeats,
                            conventions=ch["conventions"])


TIMING_LIMIT_S = 600.0        # one program's timings, in its contained child


def _time_program(source: str, entry: str, args: list, repeats: int, conventions: str = "c2c") -> list[float]:
    """Runs in a contained child: load the program, time it on every argument tuple.

    A policy finds the object API of ``conventions`` in scope, as when it played.
    """
    from c2c import program
    from c2c.schema import objects_for
    extras = {"objects": objects_for(conventions)} if entry == "policy" else None
    fn = program.load(source, entry, extras=extras).fn
    if entry == "policy":
        return time_per_state(fn, [a[0] for a in args], repeats)
    return time_per_state(lambda a: fn(a[0], a[1]), args, repeats)


def timed_contained(target: Callable[..., list], *args: Any) -> list[float]:
    """Per-state medians measured by ``target(*args)`` in a contained child (the program runs there only)."""
    from c2c import sandbox
    outcome = sandbox.run(target, *args, limits=sandbox.Limits(time_s=TIMING_LIMIT_S))
    if not outcome.ok:
        raise RuntimeError(f"the program could not be timed in its contained child: {outcome.error}")
    return outcome.value


def time_program(source: str, entry: str, args: Sequence[Sequence], repeats: int = DEFAULT_REPEATS,
                 conventions: str = "c2c") -> list[float]:
    """``source``'s ``entry`` timed on each argument tuple, in a contained child."""
    return timed_contained(_time_program, source, entry, [list(a) for a in args], repeats, conventions)


# ----------------------------------------------------------------------------- continuous champions


def _loaded_terms(champion: dict):
    from c2c import program
    return program.load(champion["source"], "terms", 2).fn if champion["source"] is not None else None


def _continuous_episode(champion: dict, env, seed: int, states: int) -> list:
    """Runs in a contained child: one episode of the stored champion, ``states`` (state, t) pairs kept."""
    policy = linear_policy(champion, _loaded_terms(champion), env)
    state, _ = env.reset(seed=seed)
    visited, t, done = [], 0, False
    while not done:
        visited.append([state, t])
        state, _, terminated, truncated, _ = env.step(policy((state, t)))
        t, done = t + 1, terminated or truncated
    return evenly(visited, states)


def _time_linear(champion: dict, env, states: list, repeats: int) -> list[float]:
    """Runs in a contained child: the whole decision ``clip(W @ normalize(phi(o, t)))`` timed on ``states``."""
    return time_per_state(linear_policy(champion, _loaded_terms(champion), env), states, repeats)


def evenly(items: list, n: int) -> list:
    """At most ``n`` items, evenly spread over ``items``."""
    if len(items) <= n:
        return list(items)
    return [items[i * len(items) // n] for i in range(n)]


def linear_policy(champion: dict, terms: Callable | None, env) -> Callable[[tuple], Any]:
    """``(state, t) -> clip(W @ normalize(phi(state, t)), low, high)``; ``terms`` None: phi is the raw observation."""
    import numpy as np
    from c2c import ars
    from c2c.envs.mujoco import to_vector
    W = np.asarray(champion["W"], dtype=np.float64)
    frozen = ars.Normalizer.from_dict(champion["normalizer"]).frozen()
    shift, scale = frozen.shift, frozen.scale
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)

    def policy(item):
        state, t = item
        x = to_vector(state) if terms is None else np.asarray(terms(state, t), dtype=np.float64)
        return np.minimum(np.maximum(W @ ((x - shift) / scale), low), high)
    return policy


def continuous_champion(path: str | Path, states: int = DEFAULT_STATES) -> dict:
    """A stored champion, its env and the states of its first test episode (played in the sandbox)."""
    from c2c import sandbox
    from c2c.continuous import TEST_SEEDS, load_champion, make_env
    champion = load_champion(path)
    seed = (champion.get("test") or {}).get("seeds", TEST_SEEDS)[0]
    env = make_env(champion["task"], champion.get("env_options"))
    outcome = sandbox.run(_continuous_episode, champion, env, seed, states, limits=sandbox.Limits(time_s=120.0))
    if not outcome.ok:
        raise RuntimeError(f"{path}: the champion's episode failed: {outcome.error}")
    visited = [(s, t) for s, t in outcome.value]
    kind = "feature map" if champion["source"] is not None else "raw-observation linear"
    return {"task": champion["task"], "file": str(path), "kind": kind, "label": champion.get("label", ""),
            "source": champion["source"], "champion": champion, "env": env, "states": visited}


def time_champion(ch: dict, repeats: int = DEFAULT_REPEATS) -> list[float]:
    """The stored champion's whole decision timed on its states, in a contained child."""
    return timed_contained(_time_linear, ch["champion"], ch["env"], ch["states"], repeats)


# ----------------------------------------------------------------------------- PPO


def ppo_missing() -> str | None:
    """None if torch and stable-baselines3 import, else why not (one sentence)."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        return (f"torch / stable-baselines3 are not importable ({e}); "
                "install the ppo extra with: pip install -e '.[ppo]' (or pip install 'c2c[ppo]')")
    return None


def atari_frames(n: int, seed: int = FRAME_SEED) -> list:
    """``n`` deterministic 4x84x84 uint8 frame stacks (the network's cost does not depend on the pixels)."""
    import numpy as np
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, ATARI_FRAMES, dtype=np.uint8) for _ in range(n)]


def ppo_rows(states: int = DEFAULT_STATES, repeats: int = DEFAULT_REPEATS,
             mujoco_states: Sequence[dict] | None = None) -> list[dict]:
    """PPO CnnPolicy and MlpPolicy rows, or skipped rows saying why."""
    why = ppo_missing()
    if why:
        return [skipped(CNN, "ppo", f"PPO skipped: {why}"), skipped(MLP, "ppo", f"PPO skipped: {why}")]
    import numpy as np
    import torch
    from gymnasium import spaces
    from stable_baselines3 import PPO
    torch.set_num_threads(1)
    note = "untrained weights; CPU, torch.set_num_threads(1)"
    constant_lr = lambda _: 3e-4  # noqa: E731 (required by the constructor, unused for inference)
    cnn = PPO.policy_aliases["CnnPolicy"](spaces.Box(0, 255, ATARI_FRAMES, np.uint8),
                                          spaces.Discrete(ATARI_ACTIONS), constant_lr)
    cnn.set_training_mode(False)
    rows = [measure(CNN, lambda obs: cnn.predict(obs, deterministic=True), atari_frames(states), repeats,
                    kind="ppo", note=note + "; deterministic random frames")]
    if mujoco_states:
        from c2c.envs.mujoco import to_vector
        obs = [to_vector(s).astype(np.float32) for s in mujoco_states]
        where = "the continuous champion's states"
    else:
        obs = list(np.random.default_rng(FRAME_SEED).standard_normal((states, 17)).astype(np.float32))
        where = "17 standard-normal values (no stored continuous champion)"
    mlp = PPO.policy_aliases["MlpPolicy"](spaces.Box(-np.inf, np.inf, obs[0].shape, np.float32),
                                          spaces.Box(-1.0, 1.0, (6,), np.float32), constant_lr)
    mlp.set_training_mode(False)
    rows.append(measure(MLP, lambda o: mlp.predict(o, deterministic=True), obs, repeats, kind="ppo",
                        note=f"{note}; {len(obs[0])} inputs: {where}"))
    return rows


# ----------------------------------------------------------------------------- the LLM call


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


# ----------------------------------------------------------------------------- other interpreters


def this_interpreter() -> dict:
    return {"implementation": platform.python_implementation(), "version": platform.python_version(),
            "executable": sys.executable}


def child_programs(discrete: Sequence[dict], continuous: Sequence[dict]) -> list[dict]:
    """What a child interpreter times: each discrete champion's ``policy`` and each feature map's ``terms``.

    ``discrete`` items come from :func:`discrete_champion`, ``continuous`` items from
    :func:`continuous_champion` (the raw-observation baselines have no program and are left out).
    """
    out = [{"name": f"{ch['game']} champion policy(state)", "kind": "controller", "entry": "policy",
            "source": ch["source"], "args": [[s] for s in ch["states"]],
            "conventions": ch.get("conventions", "c2c")} for ch in discrete]
    for ch in continuous:
        if ch.get("source") is not None:
            out.append({"name": f"{ch['task']} feature map phi(o, t) only", "kind": "feature map", "entry": "terms",
                        "source": ch["source"], "args": [[s, t] for s, t in ch["states"]]})
    return out


_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from c2c.latency import _time_in_child; _time_in_child()"


def python_rows(python: str, programs: Sequence[dict], repeats: int = DEFAULT_REPEATS,
                timeout_s: float = 900.0) -> list[dict]:
    """``programs`` (see :func:`child_programs`) timed by the same protocol in a child process of ``python``.

    The child imports only the standard library and c2c's stdlib-only modules; each
    program is checked and timed there in a contained child of its own, as here.
    Rows are skipped, saying why, if ``python`` cannot run the child.
    """
    def all_skipped(why: str) -> list[dict]:
        return [dict(skipped(f"{p['name']} [{python}]", p["kind"], why), python={"executable": python})
                for p in programs]
    job = json.dumps({"repeats": repeats, "programs": [{**{k: p[k] for k in ("entry", "source", "args")},
                                                         "conventions": p.get("conventions", "c2c")}
                                                        for p in programs]})
    try:
        done = subprocess.run([python, "-c", _CHILD, str(ROOT)], input=job, capture_output=True, text=True,
                              timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired) as e:
        return all_skipped(f"{python} could not time the programs: {type(e).__name__}: {e}")
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no error output)"])[-1]
        return all_skipped(f"{python} could not time the programs (exit {done.returncode}): {last}; "
                           "it needs CPython 3.11 or newer")
    reply = json.loads(done.stdout)
    where = {k: reply[k] for k in ("implementation", "version", "executable")}
    label = f"{where['implementation']} {where['version']} {python}"
    return [{"name": f"{p['name']} [{label}]", "kind": p["kind"], "source": "measured",
             "states": len(per_state), "repeats": repeats, **summarize(per_state),
             "note": f"timed in a child process of {where['executable']}", "python": where}
            for p, per_state in zip(programs, reply["per_state_ns"])]


def _time_in_child() -> None:
    """The child's side of :func:`python_rows`: programs as JSON on stdin, per-state medians as JSON on stdout."""
    from c2c import program
    job = json.load(sys.stdin)
    per_state = []
    for p in job["programs"]:
        program.check(p["source"], p["entry"], 1 if p["entry"] == "policy" else 2)
        per_state.append(time_program(p["source"], p["entry"], p["args"], job["repeats"], p.get("conventions", "c2c")))
    json.dump({**this_interpreter(), "per_state_ns": per_state}, sys.stdout)


def interpreter_speedups(rows: Sequence[dict]) -> list[dict]:
    """For each program timed under several interpreters: each one's median against the first one's."""
    by_program: dict[str, list[dict]] = {}
    for r in rows:
        if r.get("python") and r["source"] == "measured":
            by_program.setdefault(r["name"].rsplit(" [", 1)[0], []).append(r)
    out = []
    for program_name, timed in by_program.items():
        base = timed[0]
        for r in timed[1:]:
            out.append({"program": program_name, "baseline": base["python"]["executable"],
                        "python": r["python"]["executable"], "version": r["python"]["version"],
                        "speedup": base["median_s"] / r["median_s"]})
    return out


# ----------------------------------------------------------------------------- everything


def run(states: int = DEFAULT_STATES, repeats: int = DEFAULT_REPEATS, *, ppo: bool = True,
        runs: Path = RUNS, continuous: Path = CONTINUOUS, cassettes: Path = CASSETTES,
        pythons: Sequence[str] = (), log: Callable[[str], None] = lambda _: None) -> dict:
    """Measure every row; return the JSON-able result (see :func:`table`).

    ``pythons``: other interpreters to time the pure-Python part under (:func:`python_rows`);
    when given, this interpreter is timed the same way first, as their baseline.
    """
    rows, mujoco_states, played_discrete, played_continuous = [], None, [], []
    for path in discrete_runs(runs):
        log(f"playing the champion of {path} to collect its states")
        ch, per_state = time_discrete_champion(path, states, repeats)
        played_discrete.append(ch)
        rows.append(row(f"{ch['game']} champion policy(state)", per_state, repeats,
                        note=f"{ch['run']}; object API included; timed in a contained child; "
                             f"episode score {ch['score']}, {ch['ticks']} ticks"))
    for path in continuous_champions(continuous, runs):
        log(f"playing the stored continuous champion {path}")
        ch = continuous_champion(path, states)
        played_continuous.append(ch)
        rows.append(row(f"{ch['task']} {ch['kind']} clip(W @ normalize(phi(o, t)))", time_champion(ch, repeats),
                        repeats, note=f"{ch['file']}; {ch['label']}; timed in a contained child"))
        if mujoco_states is None and ch["task"] == "halfcheetah":
            mujoco_states = [s for s, _ in ch["states"]]
    if ppo:
        log("timing the PPO policies")
        rows += ppo_rows(states, repeats, mujoco_states)
    if pythons:
        programs = child_programs(played_discrete, played_continuous)
        for python in [sys.executable, *pythons]:
            log(f"timing the programs under {python}")
            rows += python_rows(python, programs, repeats)
    rows += llm_rows(cassettes)
    rows += paper_rows()
    return {"format": FORMAT, "states": states, "repeats": repeats, "clock": "time.perf_counter_ns",
            "machine": {"python": platform.python_version(), "executable": sys.executable,
                        "implementation": platform.python_implementation(),
                        "processor": platform.processor() or platform.machine(), "platform": platform.platform()},
            "rows": rows, "ratios": ratios(rows), "interpreters": interpreter_speedups(rows)}


def ratios(rows: list[dict]) -> list[dict]:
    """PPO median / controller median for every measured controller and PPO row."""
    out = []
    for ppo in rows:
        if ppo["kind"] != "ppo" or ppo["source"] != "measured":
            continue
        for c in rows:
            if c["kind"] == "controller" and c["source"] == "measured":
                out.append({"ppo": ppo["name"], "controller": c["name"], "ratio": ppo["median_s"] / c["median_s"]})
    return out


def fmt_s(s: float | None) -> str:
    if s is None:
        return "-"
    if s < 1e-3:
        return f"{s * 1e6:.2f} us"
    if s < 1:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def table(result: dict) -> str:
    rows = result["rows"]
    width = max(len(r["name"]) for r in rows)
    lines = [f"decision latency: {result['states']} states x {result['repeats']} repeats, median per state, "
             "then median / p5 / p95 across states"]
    machine = result.get("machine")
    if machine:
        lines.append(f"measured in {machine['implementation']} {machine['python']} ({machine['executable']})")
    lines += [f"{'row':<{width}}  {'source':<8} {'median':>10} {'p5':>10} {'p95':>10}", "-" * (width + 44)]
    for r in rows:
        lines.append(f"{r['name']:<{width}}  {r['source']:<8} {fmt_s(r['median_s']):>10} {fmt_s(r['p5_s']):>10} "
                     f"{fmt_s(r['p95_s']):>10}")
    shown = set()
    for r in rows:
        if r["source"] == "skipped" and r["note"] not in shown:
            shown.add(r["note"])
            lines.append(r["note"])
    if result["ratios"]:
        lines.append("ratios (PPO median / controller median):")
        for q in result["ratios"]:
            lines.append(f"  {q['ppo'].split(' (')[0]} / {q['controller']}: {q['ratio']:,.0f}x")
    if result.get("interpreters"):
        lines.append("the same programs under other interpreters (first interpreter's median / this one's):")
        for q in result["interpreters"]:
            lines.append(f"  {q['program']}: {q['python']} ({q['version']}) is {q['speedup']:.2f}x as fast as "
                         f"{q['baseline']}")
    paper = dict(PAPER)
    lines.append(f"paper: PPO / controller = {paper['paper: PPO policy'] / paper['paper: c2c controller (Apple M4 Max)']:.1f}x "
                 "(76.5 us / 11.4 us)")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- command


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


def add_arguments(parser) -> None:
    parser.add_argument("--states", type=int, default=DEFAULT_STATES,
                        help=f"states per champion, from one episode it plays (default {DEFAULT_STATES})")
    parser.add_argument("--repeats", type=int, default=DEFAULT_REPEATS,
                        help=f"timings per state; the median is kept (default {DEFAULT_REPEATS})")
    parser.add_argument("--no-ppo", action="store_true", help="leave out the PPO rows")
    parser.add_argument("--python", action="append", default=[], metavar="PATH",
                        help="also time the programs under this interpreter (CPython >= 3.11; repeatable), "
                             "beside this one; e.g. --python /usr/bin/python3")
    parser.add_argument("--json", default=None, metavar="FILE", help="also write the full result as JSON")


def run_cli(args) -> int:
    if args.states < 1 or args.repeats < 1:
        print("c2c latency: --states and --repeats must be at least 1", file=sys.stderr)
        return 2
    result = run(args.states, args.repeats, ppo=not args.no_ppo, pythons=args.python,
                 log=lambda m: print(m, file=sys.stderr))
    print(table(result))
    if args.json:
        from c2c.llm.store import atomic_write_json
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0
