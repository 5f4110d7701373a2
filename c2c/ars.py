"""Augmented Random Search (Mania et al. 2018), version V2-t, as the reference runs it.

The policy is linear in a feature vector: ``a = clip(W @ normalize(x), low, high)``.
One iteration, in the words of the pseudocode:

    deltas  ~ N(0, 1), DIRECTIONS matrices shaped like W
    r+[k]   = return of W + NOISE * deltas[k]     (normalizer frozen, stats collected)
    r-[k]   = return of W - NOISE * deltas[k]     (all 2 * DIRECTIONS rollouts share one env seed)
    merge the collected stats into the normalizer
    keep the TOP directions by max(r+[k], r-[k])
    sigma   = std of the 2 * TOP returns kept
    W      += STEP / (TOP * sigma) * sum over kept k of (r+[k] - r-[k]) * deltas[k]
    every PROBE_EVERY iterations: play W (normalizer frozen) and keep the best iterate

How a rollout is played is the caller's business (:mod:`c2c.continuous` plays a
feature map on a MuJoCo task through a :mod:`c2c.parallel` executor): ``fit``
hands it a list of :class:`Rollout` requests and takes back their results in
the same order, so the fitted W never depends on who played them.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

# The reference's protocol (reference-facts section 3); every constant is an ARSConfig field.
ITERATIONS = 90           # 90 iterations x 8 directions x 2 signs = 1,440 episodes per fit
DIRECTIONS = 8
TOP = 4
STEP = 0.02
NOISE = 0.03
ENV_SEEDS = (100, 101)    # iteration i plays all its rollouts on ENV_SEEDS[i % 2]
PROBE_EVERY = 10
PROBE_SEEDS = (100,)      # the best-iterate probe: one episode
SEED = 0                  # the direction generator
REWARD_SHIFT = 0.0        # subtracted per step while training (Mania's alive-bonus trick; off here)


@dataclass(frozen=True)
class ARSConfig:
    iterations: int = ITERATIONS
    directions: int = DIRECTIONS
    top: int = TOP
    step: float = STEP
    noise: float = NOISE
    env_seeds: tuple[int, ...] = ENV_SEEDS
    probe_every: int = PROBE_EVERY
    probe_seeds: tuple[int, ...] = PROBE_SEEDS
    seed: int = SEED
    reward_shift: float = REWARD_SHIFT

    def __post_init__(self):
        if not 1 <= self.top <= self.directions:
            raise ValueError(f"top must be in 1..directions ({self.directions}), got {self.top}")
        object.__setattr__(self, "env_seeds", tuple(int(s) for s in self.env_seeds))
        object.__setattr__(self, "probe_seeds", tuple(int(s) for s in self.probe_seeds))

    @property
    def episodes(self) -> int:
        """Perturbation episodes of one fit (probes not counted): the budget."""
        return self.iterations * self.directions * 2

    @classmethod
    def for_budget(cls, episodes: int, **overrides) -> "ARSConfig":
        """The reference's settings with as many iterations as ``episodes`` pays for."""
        directions = overrides.get("directions", DIRECTIONS)
        return cls(iterations=max(1, episodes // (2 * directions)), **overrides)

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "episodes": self.episodes}

    @classmethod
    def from_dict(cls, d: dict) -> "ARSConfig":
        return cls(**{k: d[k] for k in cls.__dataclass_fields__ if k in d})


# ----------------------------------------------------------------------------- the normalizer


class Normalizer:
    """Running mean and variance of the features (Welford), with the reference's quirks.

    * the second-moment sum ``S`` starts at ONES, so a feature seen a few times
      has a variance that is not tiny;
    * a feature that has never varied (the constant term) passes through RAW,
      neither centred nor scaled;
    * it is updated only from batches (:class:`Stats`) the caller merges in; it
      never updates itself while normalizing.
    """

    def __init__(self, size: int):
        self.n = 0
        self.mean = np.zeros(size)
        self.S = np.ones(size)
        self.varied = np.zeros(size, dtype=bool)

    @property
    def size(self) -> int:
        return len(self.mean)

    @property
    def std(self) -> np.ndarray:
        if self.n < 2:
            return np.ones(self.size)
        return np.sqrt(self.S / (self.n - 1))

    def merge(self, batch: "Stats") -> None:
        """Fold a batch's count, mean and sum of squared deviations in (Chan et al.)."""
        if batch.n == 0:
            return
        n = self.n + batch.n
        delta = batch.mean - self.mean
        self.varied |= batch.varied | ((self.n > 0) & (delta != 0))
        self.S = self.S + batch.S + delta * delta * (self.n * batch.n / n)
        self.mean = self.mean + delta * (batch.n / n)
        self.n = n

    def frozen(self) -> "Frozen":
        """What a rollout needs: the shift and scale to apply (raw where never varied)."""
        shift = np.where(self.varied, self.mean, 0.0)
        scale = np.where(self.varied, self.std, 1.0)
        return Frozen(shift, scale)

    def to_dict(self) -> dict:
        return {"n": self.n, "mean": self.mean.tolist(), "S": self.S.tolist(),
                "varied": self.varied.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Normalizer":
        out = cls(len(d["mean"]))
        out.n = int(d["n"])
        out.mean = np.asarray(d["mean"], dtype=np.float64)
        out.S = np.asarray(d["S"], dtype=np.float64)
        out.varied = np.asarray(d["varied"], dtype=bool)
        return out

    def copy(self) -> "Normalizer":
        return Normalizer.from_dict(self.to_dict())


@dataclass(frozen=True)
class Frozen:
    """A normalizer frozen for one rollout: ``(x - shift) / scale``."""

    shift: np.ndarray
    scale: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (x - self.shift) / self.scale


@dataclass
class Stats:
    """Count, mean and sum of squared deviations of the features one rollout saw."""

    n: int
    mean: np.ndarray
    S: np.ndarray
    varied: np.ndarray

    @classmethod
    def of(cls, rows: np.ndarray) -> "Stats":
        rows = np.asarray(rows, dtype=np.float64)
        if len(rows) == 0:
            size = rows.shape[1] if rows.ndim == 2 else 0
            return cls(0, np.zeros(size), np.zeros(size), np.zeros(size, dtype=bool))
        mean = rows.mean(axis=0)
        return cls(len(rows), mean, ((rows - mean) ** 2).sum(axis=0),
                   (rows != rows[0]).any(axis=0))


# ----------------------------------------------------------------------------- the search


@dataclass(frozen=True)
class Rollout:
    """One episode to play: weights, frozen normalizer, env seed, and whether to collect stats."""

    W: np.ndarray
    normalizer: Frozen
    seed: int
    collect: bool
    reward_shift: float = 0.0


@dataclass
class Result:
    """What came back from one rollout. ``error`` is set when the rollout failed."""

    ret: float                    # the return, minus reward_shift per step when training
    steps: int
    stats: Stats | None = None
    error: str | None = None
    displacement: float | None = None


def update(W: np.ndarray, deltas: np.ndarray, r_plus: np.ndarray, r_minus: np.ndarray,
           top: int, step: float) -> np.ndarray:
    """One ARS V2-t step: the new W from the directions and their returns."""
    order = np.argsort(-np.maximum(r_plus, r_minus), kind="stable")[:top]
    sigma = np.std(np.concatenate([r_plus[order], r_minus[order]]))
    if sigma == 0:                       # every kept return equal: no direction to follow
        return W.copy()
    direction = np.zeros_like(W)
    for k in order:                      # a fixed order: the same floats whoever played
        direction += (r_plus[k] - r_minus[k]) * deltas[k]
    return W + step / (top * sigma) * direction


@dataclass
class Fit:
    """The outcome of one fit: the best probed iterate and how the search went."""

    W: np.ndarray                         # the best probed iterate
    normalizer: Normalizer                # as it was when that iterate was probed
    best_probe: float
    best_iteration: int
    curve: list[dict]                     # per iteration: mean/max of r+-, probe return if any
    episodes: int = 0                     # rollouts played, probes included
    env_steps: int = 0
    failures: list[dict] = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict:
        return {"W": self.W.tolist(), "normalizer": self.normalizer.to_dict(),
                "best_probe": self.best_probe, "best_iteration": self.best_iteration,
                "curve": self.curve, "episodes": self.episodes, "env_steps": self.env_steps,
                "failures": self.failures}

    @classmethod
    def from_dict(cls, d: dict) -> "Fit":
        """The inverse of ``to_dict`` (W and the normalizer come back as the same floats)."""
        return cls(W=np.asarray(d["W"], dtype=np.float64), normalizer=Normalizer.from_dict(d["normalizer"]),
                   best_probe=d["best_probe"], best_iteration=d["best_iteration"], curve=list(d["curve"]),
                   episodes=d.get("episodes", 0), env_steps=d.get("env_steps", 0),
                   failures=list(d.get("failures", [])))


def fit(config: ARSConfig, actions: int, features: int,
        play: Callable[[Sequence[Rollout]], list[Result]], progress: Callable[[dict], None] | None = None) -> Fit:
    """Fit W (``actions`` x ``features``, from zero) by ARS; ``play`` runs rollouts in order."""
    c = config
    rng = np.random.default_rng(c.seed)
    W = np.zeros((actions, features))
    normalizer = Normalizer(features)
    best: Fit | None = None
    curve: list[dict] = []
    episodes = env_steps = 0
    failures: list[dict] = []
    for iteration in range(c.iterations):
        seed = c.env_seeds[iteration % len(c.env_seeds)]
        deltas = rng.standard_normal((c.directions, actions, features))
        frozen = normalizer.frozen()
        requests = [Rollout(W + sign * c.noise * delta, frozen, seed, True, c.reward_shift)
                    for delta in deltas for sign in (+1, -1)]
        results = play(requests)
        for k, r in enumerate(results):
            if r.error:
                failures.append({"iteration": iteration, "direction": k // 2, "sign": "+-"[k % 2],
                                 "seed": seed, "error": r.error, "steps": r.steps})
            if r.stats is not None:
                normalizer.merge(r.stats)             # in request order
        episodes += len(results)
        env_steps += sum(r.steps for r in results)
        r_plus = np.array([r.ret for r in results[0::2]])
        r_minus = np.array([r.ret for r in results[1::2]])
        W = update(W, deltas, r_plus, r_minus, c.top, c.step)
        point = {"iteration": iteration + 1,
                 "mean_return": float(np.mean(np.concatenate([r_plus, r_minus]))),
                 "max_return": float(max(r_plus.max(), r_minus.max()))}
        if (iteration + 1) % c.probe_every == 0 or iteration + 1 == c.iterations:
            frozen = normalizer.frozen()
            probes = play([Rollout(W, frozen, s, False) for s in c.probe_seeds])
            episodes += len(probes)
            env_steps += sum(r.steps for r in probes)
            probe = float(np.mean([r.ret for r in probes]))
            point["probe_return"] = probe
            if best is None or probe > best.best_probe:
                best = Fit(W.copy(), normalizer.copy(), probe, iteration + 1, curve)
        point.update(episodes=episodes, env_steps=env_steps)
        curve.append(point)
        if progress is not None:
            progress(point)
    best.episodes, best.env_steps, best.failures = episodes, env_steps, failures
    return best
