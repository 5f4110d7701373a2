"""``c2c transfer RUN [RUN ...]``: the Flappy Bird dynamics-transfer study (:mod:`c2c.transfer`), its
arguments, the command line it records, and its output."""
from __future__ import annotations

import shlex
import sys

from c2c import refit as _refit
from c2c.parallel import make_executor
from c2c.transfer import ALL_EIGHT, FORMAT, load_program, table, transfer


def add_arguments(parser) -> None:
    parser.add_argument("program", metavar="RUN|PROGRAM", nargs="+",
                        help="one or more run folders or run.json files (each one's champion is used), "
                             "or .py programs; each is studied on every change")
    parser.add_argument("--variants", nargs="+", default=list(ALL_EIGHT), choices=ALL_EIGHT, metavar="VARIANT",
                        help=f"dynamics changes to study (default all eight: {' '.join(ALL_EIGHT)})")
    parser.add_argument("--refit", nargs="+", default=["coordinate"], choices=_refit.METHODS,
                        help="search method(s); several run one after the other (default coordinate)")
    parser.add_argument("--budget", type=int, default=None,
                        help="env steps per refitted cell (coordinate: default the full two passes)")
    parser.add_argument("--cma-budget", type=int, default=None,
                        help="env steps per cell for cma when it differs from --budget")
    parser.add_argument("--workers", type=int, default=None, help="rollout processes (default all cores)")
    parser.add_argument("--out", default=None, help="write the full results as JSON here")


def command(args) -> str:
    """The ``c2c transfer`` command line that regenerates these results."""
    parts = ["c2c", "transfer", *(str(p) for p in args.program)]
    if list(args.variants) != list(ALL_EIGHT):
        parts += ["--variants", *args.variants]
    parts += ["--refit", *args.refit]
    if args.budget is not None:
        parts += ["--budget", str(args.budget)]
    if args.cma_budget is not None:
        parts += ["--cma-budget", str(args.cma_budget)]
    if args.out:
        parts += ["--out", str(args.out)]
    return " ".join(shlex.quote(p) for p in parts)


def run_cli(args) -> int:
    from c2c.program import ProgramError
    sources = []
    for program in args.program:
        try:
            sources.append(load_program(program))
        except (OSError, ValueError, ProgramError) as e:
            print(f"c2c transfer: {program}: {e}", file=sys.stderr)
            return 2
    budgets = {m: (args.cma_budget if m == "cma" and args.cma_budget else args.budget) for m in args.refit}
    if "cma" in budgets and budgets["cma"] is None:
        print("c2c transfer: --refit cma needs --budget or --cma-budget (env steps per cell)", file=sys.stderr)
        return 2
    out = {"format": FORMAT, "command": command(args), "champions": []}
    executor = make_executor("process", args.workers)
    try:
        for program, source in zip(args.program, sources):
            entry = {"from": str(program), "source": source, "studies": {}}
            for method in args.refit:
                try:
                    study = transfer(source, args.variants, method, budget=budgets[method], executor=executor)
                except ProgramError as e:
                    print(f"c2c transfer: {program}: {e}", file=sys.stderr)
                    return 2
                entry["studies"][method] = study
                print(f"{program}\n{table(study)}\n")
            out["champions"].append(entry)
            if args.out:                     # written after every champion: an interrupted study keeps its part
                from c2c.llm.store import atomic_write_json
                atomic_write_json(args.out, out, ensure_ascii=False)
    finally:
        executor.close()
    if args.out:
        print(f"wrote {args.out}")
    return 0
