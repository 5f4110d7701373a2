"""``c2c latency``: the decision-latency table (:mod:`c2c.latency`), its arguments and its output."""
from __future__ import annotations

import sys

from c2c.latency import DEFAULT_REPEATS, DEFAULT_STATES, run, table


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
