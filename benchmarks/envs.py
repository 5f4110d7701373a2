"""Every environment family's throughput beside its raw environment, in one run.

Runs the three family benchmarks in turn, each measuring c2c's env (state dict and names)
and the raw environment underneath it in the same process:

- ``envs_flappy.py``: ``FlappyBird.step`` against its bare physics tick, base game and variants;
- ``envs_atari.py``: ``c2c.make(game)`` against the OCAtari env it wraps;
- ``envs_mujoco.py``: ``c2c.make(task)`` against the Gymnasium MuJoCo env it wraps.

    python benchmarks/envs.py [--quick]
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import envs_atari  # noqa: E402
import envs_flappy  # noqa: E402
import envs_mujoco  # noqa: E402

if __name__ == "__main__":
    for family in (envs_flappy, envs_atari, envs_mujoco):
        print(f"== {Path(family.__file__).name}", flush=True)
        family.main()
        print(flush=True)
