"""The ``c2c`` command. Each subcommand is a thin layer over the library.

Every argparse definition of c2c is in this package: :mod:`c2c.cli.parser`
builds the parser, and one module per command group holds its commands:

- :mod:`c2c.cli.llm`: ``c2c llm pending / answer / show / verify``;
- :mod:`c2c.cli.discrete`: ``c2c synthesize``, ``replay``, ``demo``, ``eval``;
- :mod:`c2c.cli.tools`: ``c2c envs``, ``doctor``, ``cache clear``;
- :mod:`c2c.cli.baselines`: ``c2c baseline``;
- :mod:`c2c.cli.transfer`: ``c2c transfer``;
- :mod:`c2c.cli.continuous`: ``c2c fit`` and ``c2c eval-fit``;
- :mod:`c2c.cli.latency`: ``c2c latency``;
- :mod:`c2c.cli.results`: ``c2c results``.

The library never imports from here. ``main`` runs one command, mapping errors,
interrupts and SIGTERM to the exit codes of :mod:`c2c.errors`.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from c2c.cli.parser import build_parser

__all__ = ["main", "build_parser"]


def _terminate(signum, frame):
    """SIGTERM ends the command the way Ctrl-C does: running children killed, records kept."""
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    import signal

    from c2c import sandbox
    from c2c.errors import EXIT_INTERRUPTED, C2CError, one_line
    args = build_parser().parse_args(argv)
    # Set before any command imports the modules that read them (c2c.paths).
    for value, variable in ((args.global_cassettes, "C2C_CASSETTES"), (args.global_fixtures, "C2C_FIXTURES")):
        if value:
            os.environ[variable] = str(Path(value).resolve())
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        sandbox.kill_all()
        print("interrupted; everything recorded so far is kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except C2CError as e:
        if args.debug:
            raise
        print(f"c2c {args.command}: {one_line(e)}", file=sys.stderr)
        return e.exit_code
    finally:
        signal.signal(signal.SIGTERM, previous)
