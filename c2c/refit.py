"""Constant refitting: a program's numeric literals become parameters, searched without an LLM.

The program text stays fixed; only its numbers move. :class:`Constants` hoists
every numeric literal by its syntax tree (the reference's rules):

- ints and floats, never bools (nor strings, complex numbers, ``None``);
- not inside a subscript's index or a slice (``xs[0]``, ``xs[1:3]``), nor anywhere
  in the arguments of ``range(...)`` (those are counts and positions, not gains);
- one parameter per distinct value (``2`` and ``2.0`` are one value);
- a negative literal (``-3.0``: a unary minus on a constant) counts by its
  magnitude: the parameter is ``3.0`` and the minus stays in the source.

New values are written back into the ORIGINAL text, literal token by literal
token at its exact source position, so comments and layout survive, and a value
that did not change keeps its original token text: writing back the start
values gives the same source, byte for byte. A refitted program is an ordinary
program (a source text); it is checked and loaded like any other.

Two searches over the parameters, both maximising an *objective* of the program
text: by default :class:`Survival`, ticks survived in one Flappy Bird episode
(cap 20,000), the paper's; :class:`EpisodeScore` is the score of one episode of
any discrete c2c game. A search stops early once the objective's ``target`` is
reached.

- :func:`coordinate`, the reference's greedy coordinate search: each parameter in
  turn tries its value times each of :data:`MULTIPLIERS` (a zero tries
  :data:`ZERO_TRIES`) and takes the first candidate that survives strictly
  longer; :data:`PASSES` passes;
- :func:`cma_es`, CMA-ES (the ``cma`` package) over the vector of parameters,
  each scaled by its own start magnitude, under a budget in env steps.

Rollouts go through a :mod:`c2c.parallel` executor in ordered batches, and every
decision is taken from the ordered results of a whole batch, so a refit gives
the same result serial or on any number of workers. A rollout runs the program
in the worker (whose memory is capped by the pool) under a time limit; a rollout
that is stopped (time, memory) or a program that does not load scores 0 ticks,
with the reason kept as evidence.
"""
from __future__ import annotations

import ast
import math
from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

from c2c.envs.flappy import MAX_TICKS
from c2c.parallel import SerialExecutor, worker_cache
from c2c.sandbox import Limits

MULTIPLIERS = (0.25, 0.5, 0.75, 0.9, 1.1, 1.25, 1.5, 2.0, 4.0,
               -0.25, -0.5, -0.75, -0.9, -1.1, -1.25, -1.5, -2.0, -4.0)
ZERO_TRIES = (0.0, 0.1, -0.1, 0.5, 1.0, -1.0)
PASSES = 2
FALLBACK = "noop"                 # the action played when the policy raises or answers nonsense
ROLLOUT_TIME_S = Limits.for_cap(MAX_TICKS).time_s   # per rollout: the discrete loop's episode limit
VALUE_DIGITS = 12                 # significant digits of a written value
CMA_SIGMA0 = 0.3                  # CMA-ES start step, in units of each parameter's own scale
CMA_SEED = 12345
CMA_FLAT_ITERATIONS = 20          # generations of equal ticks before a CMA-ES run stops (then restarts)
METHODS = ("coordinate", "cma")


# --- constants as parameters ----------------------------------------------------------

@dataclass(frozen=True)
class Literal:
    """One numeric token of the source: its byte span, its text, and its kind."""

    start: int                    # byte offsets into the UTF-8 source
    end: int
    text: str
    is_int: bool
    line: int


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float | int
    literals: tuple[Literal, ...]

    @property
    def line(self) -> int:
        return self.literals[0].line


def _excluded_nodes(tree: ast.AST) -> set[int]:
    """ids of every node inside a subscript index, a slice, or the arguments of ``range(...)``."""
    out: set[int] = set()

    def cover(node: ast.AST) -> None:
        for sub in ast.walk(node):
            out.add(id(sub))

    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript):
            cover(node.slice)
        elif isinstance(node, ast.Slice):
            cover(node)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "range":
            for arg in (*node.args, *node.keywords):
                cover(arg)
        elif isinstance(node, ast.JoinedStr):      # f-string internals: positions are unreliable
            cover(node)
    return out


def _is_number(node: ast.AST) -> bool:
    return (isinstance(node, ast.Constant) and type(node.value) in (int, float)
            and math.isfinite(node.value))


class Constants:
    """The hoisted numeric parameters of one program, and writing new values back into it."""

    def __init__(self, source: str):
        self.source = source
        self._bytes = source.encode("utf-8")
        tree = ast.parse(source)
        line_starts = [0]
        for line in self._bytes.splitlines(keepends=True):
            line_starts.append(line_starts[-1] + len(line))
        excluded = _excluded_nodes(tree)
        found: dict[float | int, list[Literal]] = {}
        nodes = sorted((n for n in ast.walk(tree) if _is_number(n) and id(n) not in excluded),
                       key=lambda n: (n.lineno, n.col_offset))
        for n in nodes:
            start = line_starts[n.lineno - 1] + n.col_offset         # col offsets count UTF-8 bytes
            end = line_starts[n.end_lineno - 1] + n.end_col_offset
            text = self._bytes[start:end].decode("utf-8")
            found.setdefault(n.value, []).append(Literal(start, end, text, type(n.value) is int, n.lineno))
        self.parameters = [Parameter(f"c{i}", value, tuple(lits))
                           for i, (value, lits) in enumerate(found.items())]

    def __len__(self) -> int:
        return len(self.parameters)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def values(self) -> list[float | int]:
        return [p.value for p in self.parameters]

    def write(self, values: Sequence[float]) -> str:
        """The source with each parameter's literals replaced by its new value."""
        if len(values) != len(self.parameters):
            raise ValueError(f"{len(values)} values for {len(self.parameters)} parameters")
        edits = sorted((lit.start, lit.end, _token(lit, p.value, v))
                       for p, v in zip(self.parameters, values) for lit in p.literals)
        out, at = [], 0
        for start, end, text in edits:
            out += (self._bytes[at:start], text.encode("utf-8"))
            at = end
        out.append(self._bytes[at:])
        return b"".join(out).decode("utf-8")

    def moved(self, values: Sequence[float]) -> list[dict]:
        """The parameters whose value changed: name, line, old and new value."""
        return [{"name": p.name, "line": p.line, "old": p.value, "new": _clean(v)}
                for p, v in zip(self.parameters, values) if v != p.value]


def _clean(value: float) -> float | int:
    """A value as written: rounded to :data:`VALUE_DIGITS` significant digits."""
    return float(f"{float(value):.{VALUE_DIGITS}g}")


def _token(lit: Literal, old: float | int, new: float) -> str:
    if new == old:
        return lit.text
    new = _clean(new)
    if lit.is_int and new == int(new):
        text = str(int(new))
    else:
        text = repr(float(new))                           # always a float token: "2.0", "1e-05"
    return f"({text})" if text.startswith("-") else text  # (-x): precedence stays as it was


def format_moved(moved: list[dict]) -> str:
    return ", ".join(f"{m['name']}: {m['old']:g} -> {m['new']:g}" for m in moved) or "none"


# --- one rollout -------------------------------------------------------------------------

def _env(variant: str | None, cap: int):
    from c2c.envs import make
    return worker_cache(("refit-flappy", variant, cap), lambda: make("flappy", variant=variant, max_ticks=cap))


def survival(source: str, variant: str | None, cap: int = MAX_TICKS, time_s: float = ROLLOUT_TIME_S) -> dict:
    """Play one Flappy episode of ``source`` on ``variant`` in a fresh contained child; the objective is ``ticks``.

    Called in an executor worker (or the host): the worker keeps the env, the
    child plays a copy of it. A policy that raises or returns a non-action
    plays :data:`FALLBACK` (counted). A program that does not load (``end``
    "rejected"), or a rollout stopped by the episode's time limit ("timeout"), one
    decision's limit ("slow"), the memory limit ("memory") or killed, scores
    ``ticks`` = 0 with the reason in ``error`` (``env_steps`` counts what was played,
    when known).
    """
    from c2c import sandbox
    outcome = sandbox.run(_survive, source, _env(variant, cap), limits=sandbox.Limits(time_s=time_s))
    if outcome.ok:
        return outcome.value
    return {"ticks": 0, "env_steps": 0, "end": outcome.status, "fallbacks": 0, "error": outcome.error}


def _survive(source: str, env) -> dict:
    """Runs in the contained child: the discrete runner's episode (:func:`c2c.rollout.play_episode`)."""
    from c2c import program
    from c2c.rollout import play_episode
    try:
        policy = program.load(source, "policy", extras=program.policy_extras(env))
    except program.ProgramError as e:
        return {"ticks": 0, "env_steps": 0, "end": "rejected", "fallbacks": 0, "error": str(e)}
    ep = play_episode(policy, env, seed=None, fallback=FALLBACK, keep_last=0)
    stopped = ep.stopped
    if stopped:        # a time, decision-time or memory limit: scores 0, the reason kept
        return {"ticks": 0, "env_steps": ep.ticks, "end": stopped["kind"], "fallbacks": ep.fallbacks,
                "error": stopped["message"]}
    return {"ticks": ep.ticks, "env_steps": ep.ticks, "end": ep.end, "fallbacks": ep.fallbacks, "error": None}


# --- objectives ------------------------------------------------------------------------

class Objective(Protocol):
    """What a refit maximises: one rollout of a program text, scored.

    Calling it returns a dict with ``value`` (higher is better), ``env_steps``,
    ``end`` and ``error`` (None, or why the rollout failed: a failed rollout
    scores its worst value). It is sent to executor workers, so it must pickle.
    """

    name: str             # what it is played on, for summaries and progress bars ("narrow")
    unit: str             # what value counts ("ticks", "points")
    target: float         # a search stops once the best value reaches it

    def __call__(self, source: str) -> dict: ...


@dataclass(frozen=True)
class Survival:
    """Ticks survived in one Flappy Bird episode on ``variant`` (None: the base game), capped at ``cap``."""

    variant: str | None = None
    cap: int = MAX_TICKS
    time_s: float = ROLLOUT_TIME_S
    unit = "ticks"

    @property
    def name(self) -> str:
        return str(self.variant)

    @property
    def target(self) -> float:
        return self.cap

    def __call__(self, source: str) -> dict:
        r = survival(source, self.variant, self.cap, self.time_s)
        return {**r, "value": r["ticks"]}


@dataclass(frozen=True)
class EpisodeScore:
    """The score of one episode of discrete game ``game`` (any c2c env name, with ``options``).

    The episode is the one a discrete revision run plays: reset ``seed``, the
    game's fallback action, the time limits of its episode cap (see
    :func:`c2c.rollout.play_contained`). A stopped episode, or one whose program
    does not load, scores ``-inf``. ``target`` (default: none) ends a search early.
    """

    game: str
    options: tuple = ()               # (name, value) pairs of env options, sorted
    seed: int | None = 42
    target: float = math.inf
    unit = "points"

    @classmethod
    def of(cls, game: str, options: dict | None = None, **kw: Any) -> "EpisodeScore":
        return cls(game, tuple(sorted((options or {}).items())), **kw)

    @property
    def name(self) -> str:
        return self.game + "".join(f" {k}={v!r}" for k, v in self.options)

    def __call__(self, source: str) -> dict:
        from c2c import prompts
        from c2c.discrete import episode_cap
        from c2c.envs import make
        from c2c.rollout import play_contained
        env = worker_cache(("refit-episode", self.game, self.options), lambda: make(self.game, **dict(self.options)))
        ep = play_contained(source, lambda: env, seed=self.seed, fallback=prompts.facts(self.game).fallback,
                            limits=Limits.for_cap(episode_cap(env)))
        stopped = ep.stopped
        return {"value": ep.score if not stopped and ep.score is not None else -math.inf,
                "env_steps": ep.env_steps or 0, "end": stopped["kind"] if stopped else ep.end,
                "fallbacks": ep.fallbacks, "error": stopped["message"] if stopped else None}


def objective_of(objective: "Objective | str | None", cap: int = MAX_TICKS) -> "Objective":
    """``objective`` itself, or for a Flappy variant name (None: the base game) ``Survival(variant, cap)``."""
    if objective is None or isinstance(objective, str):
        return Survival(objective, cap)
    return objective


# --- the searches ---------------------------------------------------------------------

@dataclass
class Refit:
    """What one refit did: its method, spend, and the constants it moved."""

    method: str
    objective: str                # what it was played on (the objective's name: a variant, a game)
    before: float                 # the objective's value for the start program (ticks survived, points)
    after: float                  # ... and for the refitted program
    env_steps: int                # every env step of the search, the start's rollout included
    rollouts: int
    values: list
    moved: list[dict]
    source: str                   # the refitted program
    budget: int | None = None
    errors: list[str] = field(default_factory=list)   # distinct rollout failures (evidence)
    notes: list[str] = field(default_factory=list)    # how the search ended
    unit: str = "ticks"           # what before and after count ("ticks", "points")

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    def summary(self) -> str:
        return (f"{self.method} on {self.objective}: {self.before} -> {self.after} {self.unit}, "
                f"{self.env_steps:,} env steps, moved {format_moved(self.moved)}")


class _Search:
    """Evaluates batches of value vectors in order, counting env steps; keeps the best."""

    def __init__(self, constants: Constants, objective: Objective, executor, budget, progress):
        self.constants, self.objective, self.budget = constants, objective, budget
        self.executor = executor or SerialExecutor()
        self.env_steps = self.rollouts = 0
        self.errors: list[str] = []
        self.notes: list[str] = []
        self.bar = None
        if progress:
            from tqdm.auto import tqdm
            self.bar = tqdm(total=budget, unit="step", desc=f"refit {objective.name}", leave=True)

    def spent(self) -> bool:
        return self.budget is not None and self.env_steps >= self.budget

    def reached(self, best: float) -> bool:
        return best >= self.objective.target

    def evaluate(self, batch: list[list[float]]) -> list[float]:
        sources = [self.constants.write(v) for v in batch]
        results = self.executor.map(self.objective, [(s,) for s in sources])     # each in a worker
        for r in results:
            self.env_steps += r["env_steps"]
            self.rollouts += 1
            if r["error"] and r["error"] not in self.errors:
                self.errors.append(r["error"])
        if self.bar is not None:
            self.bar.update(sum(r["env_steps"] for r in results))
        return [r["value"] for r in results]

    def result(self, method: str, before: int, after: int, values: list) -> Refit:
        if self.bar is not None:
            # A search that ends before its budget is done, not cut short: its bar ends full, at
            # the steps it took (a notebook bar closed below its total is drawn as a failure).
            self.bar.total = self.bar.n
            widgets = getattr(self.bar, "container", None)      # tqdm.notebook draws from its widget's max
            if widgets is not None:
                widgets.children[1].max = max(self.bar.n, 1)
            self.bar.refresh()
            self.bar.close()
        values = [p.value if v == p.value else _clean(v) for p, v in zip(self.constants.parameters, values)]
        return Refit(method=method, objective=self.objective.name, unit=self.objective.unit, before=before, after=after,
                     env_steps=self.env_steps, rollouts=self.rollouts, values=values,
                     moved=self.constants.moved(values), source=self.constants.write(values),
                     budget=self.budget, errors=self.errors, notes=self.notes)


def candidates(value: float) -> list[float]:
    """What the coordinate search tries for one parameter, in order (the value itself left out)."""
    tries = ZERO_TRIES if value == 0 else [value * m for m in MULTIPLIERS]
    out: list[float] = []
    for t in tries:
        t = _clean(t)
        if t != value and t not in out:
            out.append(t)
    return out


def coordinate(source: str, objective: Objective | str | None = None, *, executor=None, cap: int = MAX_TICKS,
               passes: int = PASSES, budget: int | None = None, progress: bool = False) -> Refit:
    """The reference's greedy coordinate search (the first candidate that scores strictly higher wins).

    ``objective``: an :class:`Objective`, or a Flappy variant name for ``Survival(variant, cap)``.

    All candidates of one parameter form one ordered batch; the first of them (in
    :func:`candidates` order) that beats the current best is taken, exactly as if
    they had been tried one by one. ``budget`` (env steps), if given, stops the
    search before a batch once it is spent.
    """
    constants = Constants(source)
    search = _Search(constants, objective_of(objective, cap), executor, budget, progress)
    values = list(constants.values)
    before = best = search.evaluate([values])[0]
    for _ in range(passes):
        for i in range(len(values)):
            if search.reached(best) or search.spent():
                break
            tries = candidates(values[i])
            scores = search.evaluate([values[:i] + [t] + values[i + 1:] for t in tries])
            for t, s in zip(tries, scores):
                if s > best:
                    values[i], best = t, s
                    break
    return search.result("coordinate", before, best, values)


def cma_es(source: str, objective: Objective | str | None = None, *, budget: int, executor=None, cap: int = MAX_TICKS,
           sigma0: float = CMA_SIGMA0, seed: int = CMA_SEED, popsize: int | None = None,
           progress: bool = False) -> Refit:
    """CMA-ES over the parameters, value_i = start_i + scale_i * x_i with scale_i = |start_i|
    (1 for a zero), from x = 0; minimises minus the objective's value. When a CMA-ES run stops
    on its own it restarts from the start with twice the population (IPOP); the search ends when
    ``budget`` env steps are spent or the objective's target (Flappy: the cap) is reached. Keeps
    the best vector seen (the start included). ``objective`` as for :func:`coordinate`.
    """
    import cma
    if budget is None or budget <= 0:
        raise ValueError("CMA-ES needs a positive budget in env steps")
    constants = Constants(source)
    search = _Search(constants, objective_of(objective, cap), executor, budget, progress)
    start = [float(v) for v in constants.values]
    before = best = search.evaluate([list(constants.values)])[0]
    best_values = list(constants.values)
    if not start:
        return search.result("cma", before, best, best_values)
    scale = [abs(v) if v != 0 else 1.0 for v in start]
    dims = max(len(start), 2)     # cma has no 1-D mode: a padding coordinate changes nothing
    restart = 0
    while not search.reached(best) and not search.spent():
        options = {"seed": seed + restart, "verbose": -9, "tolflatfitness": CMA_FLAT_ITERATIONS}
        if popsize:
            options["popsize"] = popsize * 2 ** restart
        es = cma.CMAEvolutionStrategy([0.0] * dims, sigma0, options)
        while not search.reached(best) and not search.spent() and not es.stop():
            xs = es.ask()
            batch = [[_clean(s + k * x) for s, k, x in zip(start, scale, xv)] for xv in xs]
            scores = search.evaluate(batch)
            es.tell(xs, [-float(s) for s in scores])
            for values, s in zip(batch, scores):
                if s > best:
                    best, best_values = s, values
        search.notes.append(f"CMA-ES run {restart} (population {es.popsize}) stopped: "
                            + (", ".join(es.stop()) or "budget or cap"))
        popsize = popsize or es.popsize
        restart += 1
    return search.result("cma", before, best, best_values)


def refit(source: str, objective: Objective | str | None = None, method: str = "coordinate", *,
          budget: int | None = None, executor=None, cap: int = MAX_TICKS, progress: bool = False) -> Refit:
    """Refit ``source``'s constants for ``objective`` (an :class:`Objective`, or a Flappy variant
    name for ``Survival(variant, cap)``) with ``method`` (``coordinate`` or ``cma``)."""
    if method == "coordinate":
        return coordinate(source, objective, executor=executor, cap=cap, budget=budget, progress=progress)
    if method == "cma":
        if budget is None:
            raise ValueError("CMA-ES needs a budget in env steps")
        return cma_es(source, objective, budget=budget, executor=executor, cap=cap, progress=progress)
    raise ValueError(f"unknown refit method {method!r}; use one of: {', '.join(METHODS)}")
