"""The utility commands: ``c2c envs`` (every environment), ``doctor`` (containment layers), ``cache clear``."""
from __future__ import annotations


def cmd_envs(args) -> int:
    from c2c.envs import specs
    for s in specs():
        if args.family and s.family != args.family:
            continue
        print(f"{s.name}  [{s.family}]  {s.summary}")
        print(f"    actions: {', '.join(s.actions)}")
        if s.variants:
            print(f"    variants: {', '.join(s.variants)}")
        if s.facts is not None:
            print(f"    mission (the prompt's): {s.facts.mission}")
            print(f"    fallback action: {s.facts.fallback}; player entity: {s.facts.player}")
        for opt, meaning in s.options.items():
            print(f"    --{opt}: {meaning}")
    return 0


def cmd_doctor(args) -> int:
    from c2c import sandbox
    report = sandbox.layers()
    print("containment layers of a contained child on this machine:")
    for name, state in report["layers"].items():
        print(f"  {name:<32} {state}")
    print("what a probe child meets under them:")
    for name, value in report["probe"].items():
        print(f"  {name:<32} {value}")
    off = [n for n, s in report["layers"].items() if s != "on"]
    if off:
        print(f"warning: {len(off)} layer(s) unavailable here: {', '.join(off)}; the others still hold")
    return 0


def cmd_cache_clear(args) -> int:
    from c2c.memo import Memo
    memo = Memo(args.dir)
    n = memo.clear()
    print(f"cleared {n} memo entr{'y' if n == 1 else 'ies'} from {memo.directory}")
    return 0
