"""``c2c results``: every recorded figure beside the paper's (and, on demand, each champion's decision time)."""
from __future__ import annotations


def cmd_results(args) -> int:
    from c2c import results
    from c2c.llm.store import atomic_write_json
    reactivity = None
    if args.measure_latency:
        from c2c import latency
        reactivity = latency.measure_reactivity()
        atomic_write_json(results.REACTIVITY, reactivity, allow_nan=False)
    result = results.collect(reevaluate=args.reevaluate, reactivity=reactivity)
    print(results.table(result))
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0
