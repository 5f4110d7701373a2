"""Discrete revision: the LLM writes ``policy(state)``, plays it, and revises it from its own play.

The loop of the paper's Atari and Flappy Bird sections (reference-facts section 4):
one LLM call per episode (N calls for N episodes), each revising the MOST RECENT
program from the feedback of its episode; the best program so far (the
champion) is banked by (score, ticks survived, fewer fallback actions). A reply
that does not parse, or whose program is rejected or crashes at once, still
counts as a call: the previous program plays that episode and the failure goes
into the next prompt.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from c2c import feedback, prompts, sandbox
from c2c.llm import LLM, Cassette, Request
from c2c.memo import Memo
from c2c.program import ProgramError, extract_code
from c2c.rollout import LAST_TRANSITIONS, RECORD_VERSION, Episode, play_contained
from c2c.runs import RunRecord
from c2c.schema import OBJECT_API_TEXT

DEFAULT_MODEL = "claude-haiku-4-5"      # the paper's model for Atari and Flappy Bird
DEFAULT_EPISODES = 20
DEFAULT_MAX_TOKENS = 4000
DEFAULT_SEED = 42                       # the reference resets every episode with seed 42
NO_CONTROLLER = "(none yet: this is the first round, write the first controller)"
NO_TRANSITIONS = "(none yet: no controller has played)"
FIRST_PROGRAM = "# controller.py (stand-in: no reply has produced a working controller yet)\ndef policy(state):\n    return {fallback!r}\n"


@dataclass
class Config:
    """Everything that decides a discrete run; stored in the run record as its protocol."""

    game: str
    episodes: int = DEFAULT_EPISODES
    model: str = DEFAULT_MODEL
    max_tokens: int = DEFAULT_MAX_TOKENS
    seed: int = DEFAULT_SEED
    env_options: dict = field(default_factory=dict)
    time_limit_s: float | None = None   # per episode; None: 30 s + 5 ms per tick of the cap
    memory_mb: int = sandbox.DEFAULT_MEMORY_MB
    sample: int = 0                     # which independent run: the sample index of every request it sends

    def __post_init__(self):
        from c2c.errors import BadValue, require_int
        for name, least in (("episodes", 1), ("max_tokens", 1), ("seed", 0), ("sample", 0), ("memory_mb", 1)):
            require_int(name, getattr(self, name), least)
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise BadValue(f"time_limit_s must be positive (seconds per episode) or None, not {self.time_limit_s!r}")
        if not isinstance(self.env_options, dict):
            raise BadValue(f"env_options must be a dict of env options, not {type(self.env_options).__name__}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Champion:
    """The best episode of a run so far and what it cost: the run record's ``champion``.

    ``episode`` and ``program`` are indexes into the record; ``calls`` the LLM calls up
    to and including the one that wrote the program; ``env_steps_before`` the env
    steps of the episodes before it.
    """

    episode: int
    program: int
    score: float | None
    ticks: int | None
    fallbacks: int | None
    calls: int
    env_steps_before: int

    def to_dict(self) -> dict:
        return {"episode": self.episode, "program": self.program, "score": self.score, "ticks": self.ticks,
                "fallbacks": self.fallbacks, "calls": self.calls, "env_steps_before": self.env_steps_before}


def champion_key(ep: Episode | Champion) -> tuple:
    """Higher is better: score, then ticks survived, then fewer fallback actions (of an episode or a champion)."""
    return (ep.score if ep.score is not None else float("-inf"), ep.ticks or 0, -(ep.fallbacks or 0))


def episode_cap(env) -> int | None:
    """The env's episode cap in decisions (every c2c env has ``cap``); None if it has none."""
    for e in (env, getattr(env, "unwrapped", env)):     # a MuJoCo task wraps Gymnasium's env
        if hasattr(e, "cap"):
            return e.cap
    return None


def build_prompt(*, game: str, actions: tuple[str, ...], fallback: str, controller: str | None,
                 transitions: str | None, raw_state: dict) -> str:
    text = prompts.template("discrete")
    fill = {
        "__OBJECT_API__": OBJECT_API_TEXT.rstrip("\n"),
        "__FALLBACK__": fallback,
        "__CONTROLLER__": controller.rstrip("\n") if controller else NO_CONTROLLER,
        "__TRANSITIONS__": transitions if transitions else NO_TRANSITIONS,
        "__ACTIONS__": ", ".join(actions),
        "__RAW_STATE__": feedback.abridge_state(raw_state),
        "__MISSION__": prompts.facts(game).mission,
    }
    for k, v in fill.items():
        text = text.replace(k, v)
    return text


class Revision:
    """One run of the loop. ``run()`` plays it to the end (or to a manual stop)."""

    def __init__(self, config: Config, llm: LLM, out: str | Path, *, env_factory: Callable[[], Any] | None = None,
                 memo: Memo | None = None, progress: bool = True, log: Callable[[str], None] | None = None):
        from c2c.envs import make
        self.config = config
        self.llm = llm
        self.out = Path(out)
        self.env = env_factory() if env_factory is not None else make(config.game, **config.env_options)
        self.memo = memo
        self.progress = progress
        self.log = log or print
        self.actions = tuple(self.env.action_space.names)
        self.facts = prompts.facts(config.game)
        if self.facts.fallback not in self.actions:
            raise ValueError(f"fallback {self.facts.fallback!r} is not an action of {config.game}: {self.actions}")
        cap = episode_cap(self.env)
        self.limits = (sandbox.Limits(time_s=config.time_limit_s, memory_mb=config.memory_mb)
                       if config.time_limit_s else sandbox.Limits.for_cap(cap, memory_mb=config.memory_mb))

    # -- one episode, memoised -------------------------------------------------------
    def play(self, source: str) -> Episode:
        c = self.config
        content = {"program": source, "game": c.game, "env_options": c.env_options, "seed": c.seed,
                   "fallback": self.facts.fallback, "keep_last": LAST_TRANSITIONS,
                   "record": RECORD_VERSION}
        if self.memo is not None:
            hit = self.memo.get("episode", content)
            if hit is not None:
                return Episode.from_dict(hit)
        env = self.env
        ep = play_contained(source, lambda: env, seed=c.seed, fallback=self.facts.fallback, limits=self.limits)
        if self.memo is not None and ep.stopped is None:   # a timeout depends on the machine: never memoised
            self.memo.put("episode", content, ep.to_dict())
        return ep

    # -- one call ------------------------------------------------------------------
    def ask(self, prompt: str) -> Cassette:
        c = self.config
        return self.llm.complete(Request.user(prompt, model=c.model, max_tokens=c.max_tokens, sample=c.sample))

    def load(self, reply: str, sample_state: dict) -> tuple[str | None, str | None]:
        """The program of ``reply`` if it extracts, passes the check and survives one call."""
        try:
            source = extract_code(reply, "policy")
            sandbox.trial(source, "policy", sample_args=(sample_state,),
                          limits=sandbox.Limits(time_s=10.0, memory_mb=self.config.memory_mb))
        except ProgramError as e:
            return None, str(e)
        return source, None

    def run(self) -> RunRecord:
        from tqdm.auto import tqdm
        c = self.config
        record = RunRecord.create(self.out / "run.json", kind="discrete",
                                  protocol={**c.to_dict(), "actions": list(self.actions),
                                            "fallback": self.facts.fallback, "mission": self.facts.mission,
                                            "env": self.env.unwrapped.protocol(), "llm_mode": self.llm.mode,
                                            "time_limit_s": self.limits.time_s,
                                            "last_transitions": LAST_TRANSITIONS})
        raw_state, _ = self.env.reset(seed=c.seed)
        current = FIRST_PROGRAM.format(fallback=self.facts.fallback)
        current_index = record.add_program(current, exchange=None, digest=None, error=None)
        champion: Champion | None = None
        transitions: str | None = None
        shown_controller: str | None = None
        bar = tqdm(total=c.episodes, desc=f"{c.game}", unit="episode", disable=not self.progress, leave=False)
        try:
            for number in range(1, c.episodes + 1):
                prompt = build_prompt(game=c.game, actions=self.actions, fallback=self.facts.fallback,
                                      controller=shown_controller, transitions=transitions, raw_state=raw_state)
                t0 = time.perf_counter()
                cassette = self.ask(prompt)
                record.add_time("llm", time.perf_counter() - t0)
                exchange = record.add_exchange(cassette, purpose="initial" if number == 1 else "revision")
                source, failure = self.load(cassette.response.text, raw_state)
                if source is not None:
                    current = source
                    current_index = record.add_program(source, exchange=exchange, digest=_digest(source))
                else:
                    record.add_program(None, exchange=exchange, error=failure)
                t0 = time.perf_counter()
                ep = self.play(current)
                record.add_time("env", time.perf_counter() - t0)
                is_new_best = champion is None or champion_key(ep) > champion_key(champion)
                text = feedback.episode_feedback(ep, number=number, champion=champion and champion.to_dict(),
                                                 player=self.facts.player, ignore=self.facts.ignore_contacts,
                                                 end_words=self.facts.end_words,
                                                 failure=failure)
                played = ep.to_dict()
                summary = {k: played[k] for k in ("seed", "score", "return", "ticks", "env_steps", "terminated",
                                                  "truncated", "won", "lost", "end", "errors", "fallbacks",
                                                  "stopped")}
                summary.update(program=current_index, exchange=exchange, reply_failure=failure, feedback=text,
                               champion=is_new_best)
                index = record.add_episode(summary)
                if is_new_best:
                    steps_before = sum(e["env_steps"] or 0 for e in record.episodes[:index])
                    champion = Champion(episode=index, program=current_index, score=ep.score, ticks=ep.ticks,
                                        fallbacks=ep.fallbacks, calls=number, env_steps_before=steps_before)
                    record.set_champion(champion.to_dict())
                    record.totals["env_steps_before_champion"] = steps_before
                    record.save()
                bar.update(1)
                msg = (f"episode {number:2d}: score {ep.score!s:>6}  ticks {ep.ticks!s:>6}  "
                       f"fallbacks {ep.fallbacks!s:>5}  {'reply failed: ' + failure.splitlines()[0] if failure else ''}"
                       f"{'  * champion' if is_new_best else ''}")
                if self.progress:
                    tqdm.write(msg)
                transitions = text
                shown_controller = current
            record.finish("complete")
        except BaseException:
            record.finish("interrupted")
            raise
        finally:
            bar.close()
        return record


def _digest(source: str) -> str:
    import hashlib
    return hashlib.sha256(source.encode()).hexdigest()[:16]


def episode_table(record) -> str:
    """A recorded discrete run, one line per episode, then its champion and totals."""
    lines = [f"{'ep':>3} {'score':>7} {'ticks':>7} {'fallbacks':>9}  reply", "-" * 44]
    for i, ep in enumerate(record.episodes, 1):
        mark = "  * champion" if record["champion"] and record["champion"]["episode"] == i - 1 else ""
        reply = "failed" if ep["reply_failure"] else "ok"
        lines.append(f"{i:>3} {ep['score']!s:>7} {ep['ticks']!s:>7} {ep['fallbacks']!s:>9}  {reply}{mark}")
    ch, t = record["champion"], record.totals
    if ch:
        lines.append(f"champion: episode {ch['episode'] + 1}, score {ch['score']}, {ch['ticks']} ticks, "
                     f"found after {ch['calls']} calls and {ch['env_steps_before']:,} env steps")
    est = " (estimated: manual cassettes)" if t["tokens_estimated"] else ""
    lines.append(f"totals: {t['calls']} calls, {t['input_tokens'] + t['output_tokens']:,} tokens{est}, "
                 f"{t['env_steps']:,} env steps")
    return "\n".join(lines)


def replay_run(path: Path, progress: bool = True) -> tuple[object, object, str | None]:
    """Re-run a recorded run from its cassettes (no memo) and compare it episode by episode."""
    import tempfile
    recorded = RunRecord.load(path)
    p = recorded["protocol"]
    config = Config(**{k: p[k] for k in Config.__dataclass_fields__ if k in p})
    providers = {e["provider"] for e in recorded["exchanges"] if e.get("provider")}   # older records: anthropic
    llm = LLM("replay", provider=providers.pop() if len(providers) == 1 else None)
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Revision(config, llm, tmp, memo=None, progress=progress).run()
    for i, (a, b) in enumerate(zip(recorded.episodes, fresh.episodes), 1):
        for key in ("score", "ticks", "fallbacks", "program"):
            if a[key] != b[key]:
                return recorded, fresh, f"episode {i}: recorded {key} {a[key]!r}, replayed {b[key]!r}"
    if len(recorded.episodes) != len(fresh.episodes):
        return recorded, fresh, f"recorded {len(recorded.episodes)} episodes, replayed {len(fresh.episodes)}"
    return recorded, fresh, None
