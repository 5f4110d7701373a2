"""Plots, frame strips and ipywidgets explorers for the tutorials."""
from __future__ import annotations

import base64
import difflib
import io
from typing import Any

from c2c import sandbox


def _frames_in_child(source: str, env, ticks: list[int], seed: int, fallback: str):
    """Runs in the contained child, on its copy of the host's env."""
    import numpy as np
    from PIL import Image

    from c2c import program
    from c2c.rollout import play_episode
    policy = program.load(source, "policy", extras=program.policy_extras(env))
    wanted, out, last = set(ticks), [], max(ticks)

    def frame(tick: int, state: dict) -> bool:
        if tick in wanted:
            buf = io.BytesIO()
            Image.fromarray(np.asarray(env.render(), dtype=np.uint8)).save(buf, format="PNG")
            out.append({"tick": tick, "png": base64.b64encode(buf.getvalue()).decode(), "score": state["score"][0]})
        return tick >= last

    play_episode(policy, env, seed=seed, fallback=fallback, keep_last=0, before_decision=frame)
    return out


def play_frames(source: str, game: str, *, ticks: list[int], seed: int = 42, env_options: dict | None = None,
                fallback: str = "noop", time_s: float = 120.0) -> list[dict]:
    """Frames (as PIL images) of ``source`` playing ``game`` at the given ticks, played in the sandbox.

    The env is made here (it runs no program code) and the libraries the frames
    need are loaded here: the contained child plays a copy and imports nothing new.
    """
    import numpy  # noqa: F401  (loaded before the child starts)
    from PIL import Image, PngImagePlugin  # noqa: F401

    from c2c.envs import make
    env = make(game, render_mode="rgb_array", **(env_options or {}))
    outcome = sandbox.run(_frames_in_child, source, env, sorted(ticks), seed, fallback,
                          limits=sandbox.Limits(time_s=time_s))
    if not outcome.ok:
        raise RuntimeError(f"could not play the program: {outcome.error}")
    return [dict(f, image=Image.open(io.BytesIO(base64.b64decode(f["png"])))) for f in outcome.value]


def frame_strip(frames: list[dict], title: str = ""):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(frames), figsize=(2.2 * len(frames), 3))
    for ax, f in zip(axes if len(frames) > 1 else [axes], frames):
        ax.imshow(f["image"])
        ax.set_title(f"tick {f['tick']}\nscore {f['score']}", fontsize=8)
        ax.axis("off")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def score_plot(record, paper: float | None = None, label: str = "score"):
    """Score per episode, with the champion's episode marked."""
    import matplotlib.pyplot as plt
    eps = record.episodes
    xs = list(range(1, len(eps) + 1))
    ys = [e["score"] for e in eps]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(xs, ys, "o-", color="tab:blue", label=f"{label} of the episode")
    best = []
    for e in eps:
        best.append(max([b for b in best[-1:]] + [e["score"]]) if best else e["score"])
    ax.step(xs, best, where="post", color="tab:green", alpha=0.6, label="best so far")
    ch = record["champion"]
    if ch:
        ax.plot([ch["episode"] + 1], [ch["score"]], "*", ms=16, color="gold", mec="k", label="champion")
    if paper is not None:
        ax.axhline(paper, ls="--", color="gray", label=f"paper's champion ({paper:+g})")
    ax.set_xlabel("episode (one LLM call each)")
    ax.set_ylabel(label)
    ax.set_xticks(xs)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def program_diff(a: str | None, b: str | None, name_a: str = "before", name_b: str = "after") -> str:
    lines = difflib.unified_diff((a or "").splitlines(), (b or "").splitlines(), name_a, name_b, lineterm="", n=2)
    return "\n".join(lines) or "(identical)"


def episode_explorer(record):
    """An ipywidgets slider over a run's episodes: the summary, the program that played, the feedback."""
    import html

    import ipywidgets as w
    eps, progs = record.episodes, record.programs
    out = w.HTML()

    def show(change: Any = None) -> None:
        i = slider.value - 1
        e = eps[i]
        src = progs[e["program"]]["source"] or ""
        head = (f"<b>episode {i + 1}</b>: score {e['score']}, {e['ticks']} ticks, fallbacks {e['fallbacks']}"
                f"{' — <b>new champion</b>' if e['champion'] else ''}"
                f"{'<br><i>reply failed: ' + html.escape(e['reply_failure']) + '</i>' if e['reply_failure'] else ''}")
        out.value = (f"{head}<details><summary>program {e['program']}</summary><pre>{html.escape(src)}</pre></details>"
                     f"<details><summary>feedback sent with the next prompt</summary>"
                     f"<pre>{html.escape(e['feedback'])}</pre></details>")

    slider = w.IntSlider(value=1, min=1, max=len(eps), description="episode", continuous_update=False)
    slider.observe(show, names="value")
    show()
    return w.VBox([slider, out])
