"""Steps 4 and 5 of a continuous run: the run itself, from its samples to its champion and baseline.

:class:`Synthesis` asks for the L maps, fits each usable one, selects the map
whose fit scores best on the validation seeds, refits it with fresh ARS seeds,
reports the median refit on the test seeds, and fits the raw-observation
baseline; every step lands in the run record. An interrupted run is continued
from the fits it finished (``finished_fit``); in manual mode it stops with
:class:`PendingMaps` once every prompt is written. ``fit_table`` is a run's table
(every fit, the champion, the baseline, the totals), as ``c2c fit`` prints it.
"""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Callable

from c2c import ars, parallel, program
from c2c.continuous.champion import champion_dict
from c2c.continuous.checks import map_from_reply
from c2c.continuous.config import MISSION, RAW, Config, make_env
from c2c.continuous.fitting import evaluate, fit_map
from c2c.continuous.prompt import map_samples
from c2c.llm import LLM, PendingAnswer, Request
from c2c.runs import RunRecord


def finished_fit(record: RunRecord, source: str | None, *, seed: int, purpose: str, map_index: int | None,
                 test: bool) -> dict | None:
    """The fit entry an unfinished run of the same protocol already finished for this map and seed, if any.

    A run that was interrupted (or stopped for manual answers) is continued from what it
    wrote: its protocol is the same (``RunRecord.create`` checks), so a fit of the same
    purpose, program text and ARS seed is the same computation, and its stored W,
    normalizer and evaluations are taken as they are instead of being fitted again.
    """
    old = record.previous
    if not old:
        return None
    programs = old.get("programs", [])
    for entry in old.get("fits", []):
        if (entry.get("purpose"), entry.get("map"), entry.get("ars_seed")) != (purpose, map_index, seed):
            continue
        if (entry.get("test") is not None) != test or entry.get("validation") is None:
            continue
        if map_index is not None:
            if not (0 <= map_index < len(programs)) or programs[map_index].get("source") != source:
                continue
        elif source != RAW:
            continue
        return entry
    return None


class Synthesis:
    """One continuous run: transitions, L maps, their fits, selection, refits, baseline."""

    def __init__(self, config: Config, llm: LLM, out: str | Path, executor=None, *, progress: bool = True,
                 log: Callable[[str], None] | None = None):
        self.config = config
        self.llm = llm
        self.out = Path(out)
        self.executor = executor or parallel.SerialExecutor()
        self.progress = progress
        self.log = log or print

    def request(self, prompt: str, sample: int) -> Request:
        c = self.config
        return Request.user(prompt, model=c.model, max_tokens=c.max_tokens, sample=sample)

    def synthesize(self, record: RunRecord, samples: list[dict]) -> list[dict]:
        """Ask for every map (all L before stopping in manual mode); keep each source or error.

        ``samples`` (see ``map_samples``): map i is asked with ``samples[i]["prompt"]`` and checked
        on the states of its own ``samples[i]["transitions"]``.
        """
        maps, pending = [], []
        for sample in range(self.config.maps):
            prompt, transitions = samples[sample]["prompt"], samples[sample]["transitions"]
            t0 = time.perf_counter()
            try:
                cassette = self.llm.complete(self.request(prompt, sample))
            except PendingAnswer as e:
                pending.append(e)
                continue
            record.add_time("llm", time.perf_counter() - t0)
            exchange = record.add_exchange(cassette, purpose=f"feature map {sample}")
            source, error = map_from_reply(cassette.response.text, transitions, self.config.terms)
            index = record.add_program(source, exchange=exchange, error=error,
                                       digest=program.Program(source).digest if source else None)
            maps.append({"map": index, "sample": sample, "source": source, "error": error,
                         "env_seed": samples[sample]["env_seed"], "action_seed": samples[sample]["action_seed"]})
            if error:
                self.log(f"map {sample}: skipped: {error.splitlines()[0]}")
        if pending:
            raise PendingMaps(pending)
        return maps

    def fit(self, record: RunRecord, source: str | None, *, seed: int, purpose: str, map_index: int | None,
            test: bool) -> dict:
        c = self.config
        done = finished_fit(record, source, seed=seed, purpose=purpose, map_index=map_index, test=test)
        if done is not None:
            entry = record.add_fit(done, continued=True)
            self.log(f"{purpose} of {'the raw observation' if map_index is None else f'map {map_index}'} "
                     f"(ARS seed {seed}): continued from the unfinished run at {record.path}")
            return {"entry": entry, "fit": ars.Fit.from_dict(entry), "source": source}
        config = dataclasses.replace(c.ars, seed=seed)
        t0 = time.perf_counter()
        fit = fit_map(c.task, source, config, self.executor, m=c.terms, env_options=c.env_options,
                      time_limit_s=c.rollout_time_s, progress=self.progress,
                      desc=f"{purpose} {'raw' if map_index is None else map_index} seed {seed}")
        norm = fit.normalizer
        validation = evaluate(c.task, source, fit.W, norm, c.validation_seeds, self.executor, m=c.terms,
                              env_options=c.env_options, time_limit_s=c.rollout_time_s)
        tested = evaluate(c.task, source, fit.W, norm, c.test_seeds, self.executor, m=c.terms,
                          env_options=c.env_options, time_limit_s=c.rollout_time_s) if test else None
        record.add_time("fit", time.perf_counter() - t0)
        steps = fit.env_steps + validation["env_steps"] + (tested["env_steps"] if tested else 0)
        entry = record.add_fit({"purpose": purpose, "map": map_index, "ars_seed": seed, **fit.to_dict(),
                                "validation": validation, "test": tested, "total_env_steps": steps})
        self.log(f"{purpose} of {'the raw observation' if map_index is None else f'map {map_index}'} "
                 f"(ARS seed {seed}): validation median {validation['median_return']:.2f}"
                 + (f", test median {tested['median_return']:.2f}" if tested else ""))
        return {"entry": entry, "fit": fit, "source": source}

    def median_refit(self, fits: list[dict]) -> dict:
        """The refit whose test median is the median of the refits' (the figure reported)."""
        ranked = sorted(fits, key=lambda f: f["entry"]["test"]["median_return"])
        return ranked[(len(ranked) - 1) // 2]

    def champion(self, chosen: dict, *, map_index: int | None, record: RunRecord) -> dict:
        c, e = self.config, chosen["entry"]
        return champion_dict(c.task, chosen["source"], chosen["fit"], m=c.terms,
                             ars_config=dataclasses.replace(c.ars, seed=e["ars_seed"]),
                             validation=e["validation"], test=e["test"], env_options=c.env_options,
                             map=map_index, fit_index=e["index"], run=str(record.path),
                             run_env_steps=record.totals["env_steps"])

    def run(self) -> RunRecord:
        c = self.config
        env = make_env(c.task, c.env_options)
        record = RunRecord.create(self.out / "run.json", kind="continuous",
                                  protocol={**c.to_dict(), "env": env.protocol(),
                                            "mission": MISSION if c.prompt == "informative" else None,
                                            "llm_mode": self.llm.mode,
                                            "selection": "best validation median; report the median "
                                                         "refit's test median"},
                                  meta={"executor": self.executor.kind, "workers": self.executor.workers})
        env.close()
        record.put("fits", [])
        try:
            samples = map_samples(c)
            record.put("samples", [{"map": s["map"], "env_seed": s["env_seed"], "action_seed": s["action_seed"],
                                    "steps": len(s["transitions"]), "shared": c.shared_sample} for s in samples])
            record.totals["env_steps"] += sum(s["env_steps"] for s in samples)
            maps = self.synthesize(record, samples)
            usable = [mp for mp in maps if mp["error"] is None]
            firsts = [self.fit(record, mp["source"], seed=c.fit_seed, purpose="fit", map_index=mp["map"],
                               test=False) for mp in usable]
            if firsts:
                best = max(firsts, key=lambda f: f["entry"]["validation"]["median_return"])  # first on ties
                chosen_map = best["entry"]["map"]
                record.put("selection", {"map": chosen_map, "by": "validation median",
                                         "validation": {f["entry"]["map"]: f["entry"]["validation"]["median_return"]
                                                        for f in firsts}})
                refits = [self.fit(record, best["source"], seed=s, purpose="refit", map_index=chosen_map, test=True)
                          for s in c.refit_seeds]
                chosen = self.median_refit(refits)
                champion = self.champion(chosen, map_index=chosen_map, record=record)
                champion["refit_test_medians"] = [f["entry"]["test"]["median_return"] for f in refits]
                _write_json(self.out / "champion.json", champion)
                record.set_champion({"map": chosen_map, "fit": chosen["entry"]["index"],
                                     "test_median": chosen["entry"]["test"]["median_return"],
                                     "validation_median": chosen["entry"]["validation"]["median_return"],
                                     "refit_test_medians": champion["refit_test_medians"],
                                     "file": "champion.json"})
            else:
                self.log("no usable feature map: nothing to fit")
            if c.baseline:
                raws = [self.fit(record, RAW, seed=s, purpose="baseline", map_index=None, test=True)
                        for s in c.refit_seeds]
                chosen = self.median_refit(raws)
                baseline = self.champion(chosen, map_index=None, record=record)
                baseline["refit_test_medians"] = [f["entry"]["test"]["median_return"] for f in raws]
                _write_json(self.out / "baseline.json", baseline)
                record.put("baseline", {"fit": chosen["entry"]["index"],
                                        "test_median": chosen["entry"]["test"]["median_return"],
                                        "refit_test_medians": baseline["refit_test_medians"],
                                        "file": "baseline.json"})
            record.finish("complete")
        except PendingMaps:
            record.finish("pending")
            raise
        except BaseException:
            record.finish("interrupted")
            raise
        return record


class PendingMaps(PendingAnswer):
    """Manual mode: one or more feature-map prompts wait for an answer (all were written)."""

    def __init__(self, pending: list[PendingAnswer]):
        self.pending = pending
        first = pending[0]
        super().__init__(first.key, first.prompt_path)
        keys = "\n".join(f"  {p.key}  prompt: {p.prompt_path}" for p in pending)
        self.args = (f"{len(pending)} feature-map prompt(s) need a manual answer:\n{keys}\n"
                     "Store each reply with:  c2c llm answer KEY REPLY.txt --answered-by NAME\n"
                     "then run the same command again: it continues from the recorded cassettes.",)

    def __str__(self) -> str:
        return self.args[0]


def _write_json(path: Path, data: dict) -> None:
    from c2c.llm.store import atomic_write_json
    atomic_write_json(path, data, allow_nan=False)


def fit_table(record: RunRecord) -> str:
    lines = [f"{'fit':>3} {'purpose':<8} {'map':>4} {'seed':>4} {'probe':>10} {'validation':>11} {'test':>10}",
             "-" * 56]
    for f in record.data.get("fits", []):
        test = f"{f['test']['median_return']:.2f}" if f["test"] else "-"
        lines.append(f"{f['index']:>3} {f['purpose']:<8} {'raw' if f['map'] is None else f['map']!s:>4} "
                     f"{f['ars_seed']:>4} {f['best_probe']:>10.2f} {f['validation']['median_return']:>11.2f} "
                     f"{test:>10}")
    for p in record.programs:
        if p["error"]:
            lines.append(f"map {p['index']}: skipped: {p['error'].splitlines()[0]}")
    ch, base = record["champion"], record.data.get("baseline")
    if ch:
        lines.append(f"champion: map {ch['map']}, test median {ch['test_median']:.2f} "
                     f"(median of refits {', '.join(f'{v:.2f}' for v in ch['refit_test_medians'])})")
    if base:
        lines.append(f"raw-observation ARS: test median {base['test_median']:.2f}")
    t = record.totals
    lines.append(f"totals: {t['calls']} calls, {t['input_tokens'] + t['output_tokens']:,} tokens"
                 f"{' (estimated)' if t['tokens_estimated'] else ''}, {t['env_steps']:,} env steps")
    return "\n".join(lines)
