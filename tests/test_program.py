"""Taking the code out of a reply, and the static check."""
from __future__ import annotations

import math

import pytest

from c2c import program, sandbox
from c2c.program import ProgramError, check, extract_code, load


def contained(fn, *args):
    """``fn(*args)`` in a contained child (the only place a program may be loaded), its JSON result."""
    out = sandbox.run(fn, *args, limits=sandbox.Limits(time_s=20))
    assert out.ok, out.error
    return out.value

GOOD = '''\
# controller.py
import math

LEAD = 5

def policy(state):
    objs = objects(state)
    ball, me = objs.get("ball"), objs.get("player")
    if ball is None or me is None:
        return "noop"
    target = ball.y + ball.dy * LEAD
    return "down" if me.y < target - 4 else ("up" if me.y > target + 4 else "noop")
'''


def test_extract_takes_the_block_defining_policy():
    reply = f"Here is my analysis.\n```python\nx = 1\n```\nAnd the controller:\n```python\n{GOOD}```\nDone."
    assert extract_code(reply) == GOOD


def test_extract_accepts_an_unfenced_program_and_a_cut_off_fence():
    assert extract_code(GOOD) == GOOD
    cut = "```python\ndef policy(state):\n    return 'noop'\n"
    assert extract_code(cut) == "def policy(state):\n    return 'noop'\n"


def test_extract_without_code_says_what_to_return():
    with pytest.raises(ProgramError, match="no ```python code block"):
        extract_code("I think you should move up when the ball is above.")


def test_good_program_loads_and_runs_with_the_object_api():
    state = {"ball": [[10, 50]], "ball_velocity": [[1, 2]], "player": [[140, 80]], "score": [0],
             "won": False, "lost": False}

    def play():
        p = load(GOOD)
        return [p(state), p.entry, len(p.digest)]
    assert contained(play) == ["up", "policy", 16]


def test_load_refuses_to_run_in_the_host():
    with pytest.raises(RuntimeError, match="only inside a contained child"):
        load(GOOD)
    assert not sandbox.inside()


def test_syntax_error_is_reported_with_its_line():
    with pytest.raises(ProgramError, match="does not parse.*line 2"):
        check("def policy(state):\n    return (\n")


@pytest.mark.parametrize("source, words", [
    ("import os\ndef policy(s): return 'noop'", "`import os` is not allowed"),
    ("from math import *\nimport numpy as np\ndef policy(s): return 'noop'", "`import numpy`"),
    ("from objects import objects\ndef policy(s): return 'noop'", "objects() is already in scope"),
    ("def policy(s): return s.__class__", "attribute `.__class__`"),
    ("def policy(s): return eval('1')", "`eval` is not available"),
    ("def policy(s): return getattr(s, 'ke' + 'ys')", "constant attribute name"),
    ("def policy(s): return getattr(s, '__doc__')", "is not allowed"),
    ("def policy(s):\n    g = (x for x in [1])\n    return g.gi_frame", "`.gi_frame`"),
    ("def policy(s): return __builtins__", "`__builtins__` is not available"),
    ("if __name__ == '__main__':\n    pass\ndef policy(s): return 'noop'", "names beginning with '__'"),
    ("def act(s): return 'noop'", "must define a top-level function `policy`"),
    ("def policy(): return 'noop'", "exactly 1 argument"),
    ("async def policy(s): return 'noop'", "async"),
])
def test_rules_are_explained(source, words):
    with pytest.raises(ProgramError) as e:
        check(source)
    assert words in str(e.value)


def test_every_violation_is_listed_with_its_line():
    src = "import os\nimport sys\ndef policy(s):\n    return open('x')\n"
    with pytest.raises(ProgramError) as e:
        check(src)
    assert [p.split(":")[0] for p in e.value.problems] == ["line 1", "line 2", "line 4"]


def test_math_is_the_programs_own_copy():
    def both():
        p = load("import math\nmath.pi = 3\ndef policy(s):\n    return math.pi\n")
        q = load("import math\ndef policy(s):\n    return math.pi\n")
        return [p({}), math.pi, q({})]
    assert contained(both) == [3, math.pi, math.pi]       # another program sees a clean copy


def test_runtime_import_of_anything_but_math_fails_inside():
    with pytest.raises(ProgramError, match="only `import math`"):
        check("def policy(s):\n    import os\n    return 'noop'\n")      # caught before it runs
    ns = program.namespace()
    with pytest.raises(ImportError, match="only `import math`"):
        ns["__builtins__"]["__import__"]("os")
    assert ns["__builtins__"]["__import__"]("math") is ns["math"]          # the program's own copy


def test_safe_getattr_refuses_dunders_at_run_time():
    ns = program.namespace()
    with pytest.raises(AttributeError):
        ns["__builtins__"]["getattr"](1, "__class__")
    assert ns["__builtins__"]["hasattr"](1, "__class__") is False


def test_feature_maps_take_state_and_t():
    src = "import math\ndef terms(state, t):\n    return [1.0, math.sin(t)]\n"
    assert contained(lambda: load(src, entry="terms")({}, 0)) == [1.0, 0.0]
    with pytest.raises(ProgramError, match="exactly 2 argument"):
        check("def terms(state): return []", entry="terms", arity=2)
