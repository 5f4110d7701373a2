"""``c2c baseline random|ppo GAME``: measure a baseline (:mod:`c2c.baselines`) and store it."""
from __future__ import annotations

from pathlib import Path

from c2c.baselines import BASELINES, PPO_STEPS, SEEDS, ppo_baseline, ppo_missing, random_baseline, store


def add_arguments(p) -> None:
    p.add_argument("kind", choices=("random", "ppo"), help="random: a uniform random policy; "
                   "ppo: Stable-Baselines3 PPO CnnPolicy trained on frames (the ppo extra)")
    p.add_argument("game", help="an Atari game of c2c, e.g. pong, breakout")
    p.add_argument("--steps", type=int, default=PPO_STEPS, help=f"PPO training env steps (default {PPO_STEPS:,})")
    p.add_argument("--seeds", type=int, default=len(SEEDS), help="evaluation episodes, seeds 0..N-1 (default 10)")
    p.add_argument("--out", default=str(BASELINES), help="folder of the <game>.json files (default fixtures/baselines)")


def run_cli(args) -> int:
    import sys
    from c2c.envs import spec
    try:
        family = spec(args.game).family
    except KeyError as e:
        print(f"c2c baseline: {e.args[0] if e.args else e}", file=sys.stderr)
        return 2
    if family != "atari":
        print(f"c2c baseline: {args.game} is a {family} env; baselines are measured for the Atari games "
              "(MuJoCo tasks have their raw-observation ARS baseline in c2c fit)", file=sys.stderr)
        return 2
    if args.seeds < 1 or args.steps < 1:
        print("c2c baseline: --seeds and --steps must be positive", file=sys.stderr)
        return 2
    seeds = tuple(range(args.seeds))
    if args.kind == "random":
        result, name = random_baseline(args.game, seeds), "random"
        command = f"c2c baseline random {args.game} --seeds {args.seeds}"
    else:
        why = ppo_missing()
        if why:
            print(f"c2c baseline: {why}", file=sys.stderr)
            return 2
        result = ppo_baseline(args.game, args.steps, seeds)
        name = "ppo_100k" if args.steps == PPO_STEPS else f"ppo_{args.steps}"
        command = f"c2c baseline ppo {args.game} --steps {args.steps} --seeds {args.seeds}"
    path = store(args.game, name, result, command, Path(args.out))
    print(f"{args.game} {name}: median score {result['score']} over {len(seeds)} seeds "
          f"(scores {result['scores']}), {result['env_steps']:,} training env steps")
    print(f"stored in {path}")
    return 0
