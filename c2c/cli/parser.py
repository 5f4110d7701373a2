"""The ``c2c`` argument parser, built in one place: every command, its arguments and its function.

The arguments of ``baseline``, ``transfer``, ``fit``, ``eval-fit`` and ``latency``
are added by their command modules (:mod:`c2c.cli.baselines`, ...), imported
when the parser is built.
"""
from __future__ import annotations

import argparse

from c2c.cli.discrete import cmd_demo, cmd_eval, cmd_replay, cmd_synthesize
from c2c.cli.llm import cmd_llm_answer, cmd_llm_pending, cmd_llm_show, cmd_llm_verify
from c2c.cli.results import cmd_results
from c2c.cli.tools import cmd_cache_clear, cmd_doctor, cmd_envs


def add_conventions_argument(p: argparse.ArgumentParser) -> None:
    """--conventions: c2c's documented state schema, or the reference implementation's (Atari)."""
    from c2c.schema import CONVENTIONS
    p.add_argument("--conventions", choices=CONVENTIONS, default=None,
                   help="Atari observations: c2c (default; box centres, velocities per decision) or reference "
                        "(the reference implementation's: top-left corners, last-frame velocities, its episode "
                        "rules and object API), to run controllers written for it; Flappy Bird is the same "
                        "under both")


def add_provider_arguments(p: argparse.ArgumentParser) -> None:
    """--provider and --base-url: where the LLM calls of a command go."""
    from c2c.llm import PROVIDERS
    p.add_argument("--provider", choices=PROVIDERS, default=None,
                   help="the LLM provider, part of every cassette key (default: $C2C_PROVIDER, else anthropic); "
                        "openai serves any chat-completions server")
    p.add_argument("--base-url", default=None, metavar="URL",
                   help="where live calls go, e.g. http://127.0.0.1:8000/v1 for a local server (default: "
                        "$C2C_BASE_URL, else the provider's API); not part of the key, kept in provenance")


def _with_llm_target(run):
    """``run`` with its --provider/--base-url (when it has them) reaching every LLM it builds, and its
    worker processes, as $C2C_PROVIDER/$C2C_BASE_URL for the length of the command."""
    import functools
    import os

    @functools.wraps(run)
    def wrapped(args):
        saved = {var: os.environ.get(var) for var in ("C2C_PROVIDER", "C2C_BASE_URL")}
        for flag, var in (("provider", "C2C_PROVIDER"), ("base_url", "C2C_BASE_URL")):
            if getattr(args, flag, None):
                os.environ[var] = getattr(args, flag)
        try:
            return run(args)
        finally:
            for var, value in saved.items():
                if value is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = value
    return wrapped


def build_parser() -> argparse.ArgumentParser:
    from c2c.errors import EXIT_CODES_HELP
    p = argparse.ArgumentParser(prog="c2c", description="Code to Control: LLM-written controllers that run as policies.",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--debug", action="store_true", help="on an error, show the traceback instead of one line")
    p.add_argument("--cassettes", dest="global_cassettes", default=None, metavar="DIR",
                   help="the cassette folder (default: $C2C_CASSETTES, ./cassettes, the checkout's, or the copy "
                        "installed with c2c)")
    p.add_argument("--fixtures", dest="global_fixtures", default=None, metavar="DIR",
                   help="the fixtures folder: recorded runs, baselines, results (default: $C2C_FIXTURES, "
                        "./fixtures, the checkout's, or the copy installed with c2c)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True, help="one of the commands below")
    helps: dict[str, str] = {}

    def command(name: str, help: str, **kw) -> argparse.ArgumentParser:
        helps[name] = help
        return sub.add_parser(name, description=help, **kw)

    llm = command("llm", "the LLM record/replay cache: pending, answer, show, verify")
    llm.add_argument("--cassettes", default=None, help="cassette folder (default: $C2C_CASSETTES or ./cassettes)")
    lsub = llm.add_subparsers(dest="llm_command", metavar="ACTION", required=True)
    pe = lsub.add_parser("pending", help="prompts waiting for a manual answer")
    pe.add_argument("--export", default=None, metavar="DIR",
                    help="write each prompt's exact text to DIR/KEY.txt with a DIR/KEY.json sidecar (key, model, "
                         "max_tokens, stop sequences, sha256)")
    pe.set_defaults(func=cmd_llm_pending)
    a = lsub.add_parser("answer", help="store FILE's text as the reply to a pending prompt, cut as the API would "
                                       "cut it (max_tokens, stop sequences)")
    a.add_argument("key")
    a.add_argument("file")
    a.add_argument("--answered-by", default=None, metavar="NAME",
                   help="required: who wrote the reply (a model name, or a person); kept in provenance")
    a.add_argument("--prompt-sha256", default=None, metavar="HEX",
                   help="the sha256 of the prompt text the reply was made for; refused if the prompt differs")
    a.add_argument("--sidecar", default=None, metavar="FILE",
                   help="the KEY.json written by `pending --export`: checks its key and sha256")
    a.add_argument("--model", default=None, help="the model id to store as the response model "
                                                   "(default: the --answered-by name)")
    a.set_defaults(func=cmd_llm_answer)
    s = lsub.add_parser("show", help="show a cassette or pending prompt by key or unique prefix")
    s.add_argument("key")
    s.set_defaults(func=cmd_llm_show)
    v = lsub.add_parser("verify", help="check every cassette parses, matches its key, holds no credential; "
                                       "list replies over their request's limit")
    v.add_argument("--strict", action="store_true", help="also fail (exit 1) when a reply is over its request's limit")
    v.set_defaults(func=cmd_llm_verify)

    cache = command("cache", "the local rollout memo: clear")
    csub = cache.add_subparsers(dest="cache_command", metavar="ACTION", required=True)
    c = csub.add_parser("clear", help="delete every memo entry")
    c.add_argument("--dir", default=None, help="memo folder (default: $C2C_MEMO_DIR or ~/.cache/c2c/memo)")
    c.set_defaults(func=cmd_cache_clear)

    e = command("envs", "list every environment, its actions, options and variants")
    e.add_argument("--family", choices=("flappy", "atari", "mujoco"), default=None)
    e.set_defaults(func=cmd_envs)

    sy = command("synthesize", "run the discrete revision loop on a game (writes a run record)")
    sy.add_argument("game")
    sy.add_argument("--episodes", type=int, default=20)
    sy.add_argument("--llm", default=None, help="replay (default, or $C2C_LLM), record, rewrite, live, manual")
    sy.add_argument("--model", default="claude-haiku-4-5")
    add_provider_arguments(sy)
    sy.add_argument("--seed", type=int, default=42)
    sy.add_argument("--sample", type=int, default=0,
                    help="which independent run (default 0): the sample index of every request, so run 1 asks "
                         "for fresh replies to the same prompts and records distinct cassettes")
    sy.add_argument("--out", default=None, help="run folder (default runs/GAME-sSEED)")
    sy.add_argument("--env-options", default=None, help="JSON dict of env options, e.g. '{\"variant\": \"heavy\"}'")
    add_conventions_argument(sy)
    sy.set_defaults(func=cmd_synthesize)
    rp = command("replay", "re-run a recorded run from its cassettes; check every episode reproduces")
    rp.add_argument("run", help="a run folder or its run.json")
    rp.add_argument("--quiet", action="store_true")
    rp.set_defaults(func=cmd_replay)
    ev = command("eval", "evaluate a program (a .py file or a run's champion) on an environment over seeds")
    ev.add_argument("program")
    ev.add_argument("--env", required=True)
    ev.add_argument("--variant", default=None)
    ev.add_argument("--seeds", type=int, nargs="+", default=[42])
    ev.add_argument("--time-limit", type=float, default=None, metavar="S",
                    help="seconds per episode (default: 30 s plus 5 ms per decision of the episode cap)")
    add_conventions_argument(ev)
    ev.set_defaults(func=cmd_eval)
    dr = command("doctor", "which containment layers hold on this machine, shown by a probe child")
    dr.set_defaults(func=cmd_doctor)
    dm = command("demo", "replay the recorded Pong run offline and print its episodes and champion")
    dm.add_argument("--quiet", action="store_true")
    dm.set_defaults(func=cmd_demo)

    from c2c.cli import baselines, continuous, latency, transfer   # each imports the library it wraps
    for name, text, add_arguments, run in [
        ("baseline", "measure a uniform random or a PPO baseline on an Atari game (stored in fixtures/baselines)",
         baselines.add_arguments, baselines.run_cli),
        ("transfer", "Flappy Bird dynamics transfer: zero-shot, then refit the constants where it fails",
         transfer.add_arguments, transfer.run_cli),
        ("fit", "synthesize feature maps and fit them with ARS on a MuJoCo task",
         continuous.add_fit_arguments, continuous.run_fit_cli),
        ("eval-fit", "evaluate a stored continuous champion on seeds",
         continuous.add_eval_arguments, continuous.run_eval_cli),
        ("latency", "decision latency of the recorded champions, beside PPO and the paper's figures",
         latency.add_arguments, latency.run_cli),
    ]:
        sp = command(name, text)
        add_arguments(sp)
        sp.set_defaults(func=_with_llm_target(run))

    rs = command("results", "every recorded run and champion beside the paper's tables")
    rs.add_argument("--reevaluate", action="store_true",
                    help="play every champion again from its stored program and show the fresh figure")
    rs.add_argument("--json", default=None, metavar="FILE", help="also write the full result as JSON")
    rs.add_argument("--measure-latency", action="store_true",
                    help="time every discrete champion's decisions now (as c2c latency does) and store them "
                         "in fixtures/latency/champions.json; otherwise the stored timings are shown")
    rs.set_defaults(func=cmd_results)

    # argparse wraps long subcommand names onto two lines; list them one per line ourselves.
    width = max(len(name) for name in sub.choices) + 2
    p.epilog = "commands:\n" + "\n".join(
        f"  {name:<{width}}{helps[name]}" for name in sub.choices) + "\n\n" + EXIT_CODES_HELP
    return p
