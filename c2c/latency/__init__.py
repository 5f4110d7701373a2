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

Importing this package needs only the standard library (numpy is imported where it is used).

    c2c latency [--states 300] [--repeats 5] [--python PATH ...] [--json latency.json]

One job per module, every name re-exported here (``latency.X``):

- :mod:`c2c.latency.timing`: the measurement (per-state medians, their summary, one row),
  and timing a program in a contained child;
- :mod:`c2c.latency.discrete`: discrete champions, their episode's states and timings;
- :mod:`c2c.latency.continuous`: stored continuous champions, their test episode and timings;
- :mod:`c2c.latency.ppo`: the PPO rows;
- :mod:`c2c.latency.recorded`: the LLM call's recorded latency and the paper's figures;
- :mod:`c2c.latency.interpreters`: the programs timed again under other interpreters;
- :mod:`c2c.latency.report`: every row in one run (``run``), the ratios and the table.

The ``c2c latency`` command is in :mod:`c2c.cli.latency`.
"""
from c2c.latency.continuous import continuous_champion, time_champion
from c2c.latency.discrete import discrete_champion, measure_reactivity, row_name, time_discrete_champion
from c2c.latency.interpreters import (ROOT, _time_in_child, child_programs, interpreter_speedups, python_rows,
                                      this_interpreter)
from c2c.latency.ppo import ATARI_ACTIONS, ATARI_FRAMES, CNN, FRAME_SEED, MLP, atari_frames, ppo_missing, ppo_rows
from c2c.latency.recorded import CASSETTES, PAPER, PAPER_LLM_S, llm_rows, paper_rows
from c2c.latency.report import CONTINUOUS, FORMAT, RUNS, fmt_s, ratios, run, table
from c2c.latency.timing import (DEFAULT_REPEATS, DEFAULT_STATES, TIMING_LIMIT_S, evenly, measure, row, skipped,
                                summarize, time_per_state, time_program, timed_contained)

__all__ = [
    # timing
    "DEFAULT_STATES", "DEFAULT_REPEATS", "TIMING_LIMIT_S", "time_per_state", "summarize", "measure", "row",
    "skipped", "evenly", "timed_contained", "time_program",
    # discrete
    "discrete_champion", "row_name", "time_discrete_champion", "measure_reactivity",
    # continuous
    "continuous_champion", "time_champion",
    # ppo
    "ATARI_FRAMES", "ATARI_ACTIONS", "FRAME_SEED", "CNN", "MLP", "ppo_missing", "atari_frames", "ppo_rows",
    # recorded
    "CASSETTES", "PAPER", "PAPER_LLM_S", "llm_rows", "paper_rows",
    # interpreters
    "ROOT", "this_interpreter", "child_programs", "python_rows", "_time_in_child", "interpreter_speedups",
    # report
    "FORMAT", "RUNS", "CONTINUOUS", "run", "ratios", "fmt_s", "table",
]
