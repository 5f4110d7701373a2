"""Frames for the tutorials: played through the one episode loop, in the sandbox."""
from __future__ import annotations

import subprocess
import sys

from c2c import viz

FLAPPER = "def policy(state):\n    return 'flap'\n"


def test_frames_at_the_asked_ticks_until_the_episode_ends():
    frames = viz.play_frames(FLAPPER, "flappy", ticks=[0, 5, 50_000])
    assert [f["tick"] for f in frames] == [0, 5]          # the bird hits the ceiling long before 50,000
    assert frames[0]["image"].size == (420, 600) and frames[0]["score"] == 0


def test_frames_work_in_a_fresh_interpreter():
    # the contained child imports nothing new, so nothing may be left for it to import
    code = ("from c2c import viz\n"
            f"print(len(viz.play_frames({FLAPPER!r}, 'flappy', ticks=[0, 3])))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "2"
