"""ARS and its running normalizer, on hand-computed cases and a toy objective (no env)."""
from __future__ import annotations

import numpy as np
import pytest

from c2c import ars


def test_reference_defaults_in_one_place():
    c = ars.ARSConfig()
    assert (c.iterations, c.directions, c.top, c.step, c.noise) == (90, 8, 4, 0.02, 0.03)
    assert c.env_seeds == (100, 101) and c.probe_every == 10 and c.episodes == 1440
    assert ars.ARSConfig.for_budget(1440) == c
    assert ars.ARSConfig.for_budget(160).iterations == 10
    assert ars.ARSConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError):
        ars.ARSConfig(top=9)


def test_normalizer_hand_computed():
    norm = ars.Normalizer(2)
    assert np.array_equal(norm.frozen()(np.array([3.0, -2.0])), [3.0, -2.0])   # nothing seen: raw
    norm.merge(ars.Stats.of(np.array([[1.0, 2.0], [1.0, 4.0], [1.0, 6.0]])))
    assert norm.n == 3 and np.allclose(norm.mean, [1.0, 4.0])
    assert np.allclose(norm.S, [1.0, 1.0 + 8.0])        # the second-moment sum starts at ones
    assert list(norm.varied) == [False, True]
    out = norm.frozen()(np.array([1.0, 5.0]))
    assert out[0] == 1.0                                 # the constant passes through raw
    assert out[1] == pytest.approx((5.0 - 4.0) / np.sqrt(9.0 / 2))


def test_normalizer_merge_equals_one_batch():
    rng = np.random.default_rng(3)
    rows = rng.normal(2.0, 3.0, size=(50, 4))
    whole, parts = ars.Normalizer(4), ars.Normalizer(4)
    whole.merge(ars.Stats.of(rows))
    for chunk in (rows[:7], rows[7:8], rows[8:30], rows[30:]):
        parts.merge(ars.Stats.of(chunk))
    assert parts.n == whole.n == 50
    assert np.allclose(parts.mean, rows.mean(axis=0)) and np.allclose(parts.mean, whole.mean)
    assert np.allclose(parts.S, whole.S)
    assert np.allclose(parts.S, 1.0 + ((rows - rows.mean(axis=0)) ** 2).sum(axis=0))
    restored = ars.Normalizer.from_dict(parts.to_dict())
    assert np.array_equal(restored.S, parts.S) and np.array_equal(restored.varied, parts.varied)


def test_feature_constant_within_batches_but_not_across_varies():
    norm = ars.Normalizer(2)
    norm.merge(ars.Stats.of(np.array([[1.0, 5.0], [1.0, 5.0]])))
    assert not norm.varied.any()
    norm.merge(ars.Stats.of(np.array([[1.0, 7.0], [1.0, 7.0]])))
    assert list(norm.varied) == [False, True]
    norm.merge(ars.Stats.of(np.zeros((0, 2))))            # an empty batch changes nothing
    assert norm.n == 4


def test_update_hand_computed():
    W = np.zeros((1, 2))
    deltas = np.array([[[1.0, 1.0]], [[1.0, 0.0]], [[0.0, 1.0]]])
    r_plus, r_minus = np.array([1.0, 5.0, 2.0]), np.array([0.0, 1.0, 4.0])
    # max(r+, r-) = [1, 5, 4]: the top 2 are directions 1 and 2; std of [5, 2, 1, 4] = sqrt(2.5)
    new = ars.update(W, deltas, r_plus, r_minus, top=2, step=0.1)
    expected = 0.1 / (2 * np.sqrt(2.5)) * np.array([[4.0, -2.0]])
    assert np.allclose(new, expected)
    assert np.array_equal(ars.update(W, deltas, np.ones(3), np.ones(3), top=2, step=0.1), W)


def _toy_play(target, log):
    """A deterministic 'env': return -|W - target|^2; features seen depend on the seed."""
    def play(rollouts):
        out = []
        for r in rollouts:
            log.append((r.seed, r.collect))
            ret = -float(((r.W - target) ** 2).sum())
            rows = np.array([[1.0, float(r.seed)] + [float(r.seed) + k] * (r.W.shape[1] - 2) for k in range(3)])
            out.append(ars.Result(ret, 3, ars.Stats.of(rows) if r.collect else None))
        return out
    return play


def test_fit_follows_the_protocol_and_improves():
    target = np.array([[0.5, -0.3, 0.2], [0.1, 0.4, -0.2]])
    log: list = []
    config = ars.ARSConfig(iterations=30, directions=8, top=4, step=0.05, noise=0.03, probe_every=10)
    fit = ars.fit(config, 2, 3, _toy_play(target, log))
    perturbations = [entry for entry in log if entry[1]]
    probes = [entry for entry in log if not entry[1]]
    assert len(perturbations) == 30 * 16 and len(probes) == 3
    assert [s for s, _ in perturbations[:16]] == [100] * 16 and [s for s, _ in perturbations[16:32]] == [101] * 16
    assert fit.episodes == 30 * 16 + 3 and fit.env_steps == 3 * fit.episodes
    assert fit.best_iteration in (10, 20, 30)
    assert fit.best_probe == max(p["probe_return"] for p in fit.curve if "probe_return" in p)
    assert fit.best_probe > -float((target ** 2).sum())          # better than W = 0
    assert len(fit.curve) == 30 and fit.curve[-1]["episodes"] == fit.episodes
    # the normalizer saved with W saw only perturbation rollouts, up to the probed iteration
    assert fit.normalizer.n == fit.best_iteration * 16 * 3
    assert list(fit.normalizer.varied) == [False, True, True]


def test_fit_is_deterministic_from_its_seed():
    target = np.ones((1, 2))
    a = ars.fit(ars.ARSConfig(iterations=5, probe_every=5, seed=7), 1, 2, _toy_play(target, []))
    b = ars.fit(ars.ARSConfig(iterations=5, probe_every=5, seed=7), 1, 2, _toy_play(target, []))
    c = ars.fit(ars.ARSConfig(iterations=5, probe_every=5, seed=8), 1, 2, _toy_play(target, []))
    assert np.array_equal(a.W, b.W) and not np.array_equal(a.W, c.W)


def _sigterm_is_default(_):
    import signal
    return signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_pool_workers_end_quietly_on_sigterm_whatever_handler_the_command_set(capfd):
    """c2c maps SIGTERM to KeyboardInterrupt; the pool's workers must not inherit that, or close() hangs."""
    import signal
    import time

    from c2c import parallel
    from c2c.cli import _terminate
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        pool = parallel.make_executor("process", 2)
        assert pool.map(_sigterm_is_default, [(i,) for i in range(4)]) == [True] * 4
        t0 = time.perf_counter()
        pool.close()
        assert time.perf_counter() - t0 < 10
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert "KeyboardInterrupt" not in capfd.readouterr().err
