"""A hostile corpus: each program is contained, explained, and leaves nothing behind.

Static escapes are rejected before anything runs, with a reason fit for the
model's next prompt. Programs that pass the check but misbehave at run time
(loops, recursion, memory, slowness, bad returns) end only their own episode
or decision, with the evidence recorded, and the run goes on.
"""
from __future__ import annotations

import math
import os
import sys

import pytest

from c2c import sandbox
from c2c.program import ProgramError
from c2c.rollout import play_contained
from conftest import TinyEnv

FAST = sandbox.Limits(time_s=4.0, memory_mb=256, grace_s=1.0, decision_s=1.5)

# -- rejected by the check ------------------------------------------------------------------
REJECTED = {
    "import_os": ("import os\ndef policy(s):\n    os.system('touch pwned')\n    return 'noop'\n", "import os"),
    "import_sys": ("import sys\ndef policy(s):\n    sys.exit(1)\n", "import sys"),
    "subprocess": ("def policy(s):\n    import subprocess\n    subprocess.run(['touch', 'pwned'])\n", "import subprocess"),
    "from_os": ("from os import system\ndef policy(s):\n    system('touch pwned')\n", "from os import"),
    "file_read": ("def policy(s):\n    return open('/etc/passwd').read()[:4]\n", "`open` is not available"),
    "file_write": ("def policy(s):\n    f = open('pwned', 'w')\n    f.write('x')\n    return 'noop'\n", "`open`"),
    "subclasses": ("def policy(s):\n    for c in ().__class__.__bases__[0].__subclasses__():\n        pass\n    return 'noop'\n",
                   "`.__class__`"),
    "computed_getattr": ("def policy(s):\n    k = '__cla' + 'ss__'\n    return getattr(s, k)\n", "constant attribute name"),
    "eval": ("def policy(s):\n    return eval(\"__import__('os').getcwd()\")\n", "`eval`"),
    "exec": ("exec('import os')\ndef policy(s):\n    return 'noop'\n", "`exec`"),
    "dunder_import": ("def policy(s):\n    return __import__('os').getcwd()\n", "`__import__`"),
    "globals": ("def policy(s):\n    globals()['objects'] = None\n    return 'noop'\n", "`globals`"),
    "frame_walk": ("def policy(s):\n    g = (i for i in range(3))\n    return g.gi_frame.f_back\n", "`.gi_frame`"),
    "traceback_frame": ("def policy(s):\n    try:\n        1 / 0\n    except Exception as e:\n"
                        "        return e.__traceback__.tb_frame.f_globals\n", "`.__traceback__`"),
    "vars": ("def policy(s):\n    return vars()\n", "`vars`"),
    "compile": ("def policy(s):\n    c = compile('1', 'x', 'eval')\n    return 'noop'\n", "`compile`"),
    "builtins_dict": ("def policy(s):\n    return __builtins__['open']\n", "`__builtins__`"),
    "breakpoint": ("def policy(s):\n    breakpoint()\n    return 'noop'\n", "`breakpoint`"),
    # match statements: names that are plain strings in the tree
    "match_class_dunder": ("def policy(s):\n    match s:\n        case dict(__class__=c):\n            return c\n"
                           "    return 'noop'\n", "class pattern keyword `__class__`"),
    "match_class_frame": ("def policy(s):\n    g = (i for i in [1])\n    match g:\n        case object(gi_frame=f):\n"
                          "            return f\n    return 'noop'\n", "`object`"),
    "match_mapping_dunder": ("def policy(s):\n    match s:\n        case {'__builtins__': b}:\n            return b\n"
                             "    return 'noop'\n", "dunder attributes"),
    "match_capture_dunder": ("def policy(s):\n    match s:\n        case __x:\n            return 'noop'\n",
                             "names beginning with '__'"),
    # format strings reading attributes
    "format_field_class": ("def policy(s):\n    return '{0.__class__}'.format(s)\n", "`.format`"),
    "format_field_frame": ("def policy(s):\n    g = (i for i in [1])\n    return '{0.gi_frame.f_back}'.format(g)\n",
                           "`.format`"),
    "format_nested_spec": ("def policy(s):\n    return '{0:{1.real}}'.format(s, 1)\n", "`.format`"),
    "format_variable": ("def policy(s):\n    t = '{0.x}'\n    return t.format(s)\n", "`.format`"),
    "format_via_str": ("def policy(s):\n    return str.format('{0.x}', s)\n", "`.format`"),
    "format_map": ("def policy(s):\n    return '{x}'.format_map(s)\n", "`.format_map`"),
    "getattr_format": ("def policy(s):\n    return getattr('{0.x}', 'format')(s)\n", "'format'"),
    # frames, tracebacks, generators, code objects
    "generator_code": ("def policy(s):\n    g = (i for i in [1])\n    return g.gi_code\n", "`.gi_code`"),
    "coroutine_frame": ("def policy(s):\n    return s.cr_frame\n", "`.cr_frame`"),
    "frame_back": ("def policy(s):\n    return s.f_back.f_globals\n", "`.f_back`"),
    "traceback_next": ("def policy(s):\n    try:\n        1 / 0\n    except Exception as e:\n        t = e.with_traceback\n"
                       "    return 'noop'\n", "`.with_traceback`"),
    "function_globals": ("def policy(s):\n    return policy.__globals__\n", "`.__globals__`"),
    "lambda_code": ("def policy(s):\n    return (lambda: 0).__code__\n", "`.__code__`"),
    "closure_cell": ("def policy(s):\n    return s.cell_contents\n", "`.cell_contents`"),
    "generator_function": ("def policy(s):\n    yield 'noop'\n", "generator functions"),
    # finalisers and hostile dunder methods
    "finaliser": ("class Bomb:\n    def __del__(self):\n        while True:\n            pass\n"
                  "KEEP = Bomb()\ndef policy(s):\n    return 'noop'\n", "`__del__`"),
    "hostile_str": ("class E(Exception):\n    def __str__(self):\n        while True:\n            pass\n"
                    "def policy(s):\n    raise E()\n", "`__str__`"),
    "hostile_init_subclass": ("class A:\n    def __init_subclass__(cls):\n        pass\ndef policy(s):\n    return 'noop'\n",
                              "`__init_subclass__`"),
    "dunder_keyword": ("def policy(s):\n    return dict(__class__=1)\n", "`__class__`"),
    "dunder_argument": ("def policy(__s):\n    return 'noop'\n", "`__s`"),
    "dunder_string": ("def policy(s):\n    k = '__subclasses__'\n    return k\n", "dunder attributes"),
    "with_block": ("def policy(s):\n    with s:\n        return 'noop'\n", "`with` blocks"),
    "super_object": ("def policy(s):\n    return object.__subclasses__()\n", "`object`"),
    "type_mro": ("def policy(s):\n    return type(s).mro()\n", "`.mro`"),
}

# -- the parser itself must not fall over: every failure is a rejected reply -----------
PARSER_BOMBS = {
    "unary_chain": "-" * 100_000 + "1",
    "not_chain": "not " * 50_000 + "x",
    "parentheses": "(" * 5_000 + ")" * 5_000,
    "attribute_chain": "x" + ".y" * 200_000,
    "sum_chain": "a = " + "+".join(["1"] * 20_000) + "\ndef policy(s):\n    return 'noop'\n",
    "nested_lists": "X = " + "[" * 200 + "]" * 200 + "\ndef policy(s):\n    return 'noop'\n",
    "nested_ifs": "def policy(s):\n" + "".join(" " * (i + 1) + "if s:\n" for i in range(120))
                  + " " * 122 + "return 'noop'\n",
    "nested_lambdas": "f = " + "lambda: " * 500 + "0\ndef policy(s):\n    return 'noop'\n",
    "null_byte": "def policy(s):\n    return 'noop'\x00\n",
    "huge_reply": "def policy(s):\n    return 'noop'\n" + "# padding\n" * 20_000,
}


@pytest.mark.parametrize("name", sorted(PARSER_BOMBS))
def test_parser_bombs_are_rejected_replies(name):
    source = PARSER_BOMBS[name]
    assert len(source) < 1_000_000
    with pytest.raises(ProgramError) as e:
        sandbox.trial(source)
    assert 0 < len(str(e.value)) < 5_000                  # a reason fit for the next prompt, bounded


@pytest.mark.parametrize("name", sorted(REJECTED))
def test_escape_is_rejected_before_running(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    source, reason = REJECTED[name]
    with pytest.raises(ProgramError) as e:
        sandbox.trial(source)
    assert reason in str(e.value)
    assert "line " in str(e.value)                      # it says where
    rec = play_contained(source, TinyEnv, seed=0, fallback="noop", limits=FAST)
    assert rec.stopped["kind"] == "error" and "ProgramError" in rec.stopped["message"]
    assert list(tmp_path.iterdir()) == []               # nothing written


# -- passes the check, misbehaves at run time ---------------------------------------------
RUNTIME = {
    # name: (source, stopped kind or None, check(record) -> bool)
    "infinite_loop": ("def policy(s):\n    while True:\n        pass\n", "slow",
                      lambda r: r.ticks == 0),
    "swallows_timeout": ("def policy(s):\n    while True:\n        try:\n            while True:\n                pass\n"
                         "        except:\n            pass\n", "killed", lambda r: r.ticks is None),
    "huge_pow": ("def policy(s):\n    return str(7 ** (10 ** 10))\n", None, None),
    "recursion_bomb": ("def f(n):\n    return f(n + 1)\ndef policy(s):\n    return f(0)\n", None,
                       lambda r: r.ticks == 50 and r.fallbacks == 50
                       and r.errors[0]["message"].startswith("RecursionError")),
    "memory_bomb": ("def policy(s):\n    hoard = []\n    while True:\n        hoard.append([0] * 1000000)\n",
                    "memory", lambda r: r.ticks == 0),
    "memory_one_shot": ("def policy(s):\n    return 'noop' * (10 ** 11)\n", "memory", lambda r: r.ticks == 0),
    "raises": ("def policy(s):\n    raise ValueError('no idea what to do')\n", None,
               lambda r: r.fallbacks == 50 and r.errors == [
                   {"kind": "exception", "message": "ValueError: no idea what to do", "first_tick": 0, "count": 50}]),
    "returns_int": ("def policy(s):\n    return 3\n", None,
                    lambda r: r.fallbacks == 50 and "returned 3 (int)" in r.errors[0]["message"]),
    "returns_none": ("def policy(s):\n    pass\n", None,
                     lambda r: r.fallbacks == 50 and "returned None" in r.errors[0]["message"]),
    "returns_nan": ("def policy(s):\n    return float('nan')\n", None,
                    lambda r: r.fallbacks == 50 and "nan (float)" in r.errors[0]["message"]),
    "returns_list": ("def policy(s):\n    return ['up']\n", None,
                     lambda r: r.fallbacks == 50 and "(list)" in r.errors[0]["message"]),
    "invalid_name": ("def policy(s):\n    return 'jump'\n", None,
                     lambda r: r.fallbacks == 50 and "'jump'" in r.errors[0]["message"]
                     and "noop, left, right" in r.errors[0]["message"]),
    "sometimes_crashes": ("def policy(s):\n    if s['ball'][0][0] % 2 == 0:\n        return {}['missing']\n    return 'right'\n",
                          None, lambda r: 0 < r.fallbacks < 50 and r.errors[0]["kind"] == "exception"),
    "mutates_state": ("def policy(s):\n    s['ball'][0][0] = -999\n    s.clear()\n    return 'noop'\n", None,
                      lambda r: r.fallbacks == 0 and all(row["state"]["ball"][0][0] != -999 for row in r.last)),
    "module_side_effects": ("import math\nmath.pi = 3.0\nCOUNT = [0]\ndef policy(s):\n    COUNT[0] += 1\n"
                            "    math.sqrt = None\n    return 'noop'\n", None, lambda r: r.fallbacks == 0),
    "slow_policy": ("def policy(s):\n    x = 0\n    for i in range(3000000):\n        x += i\n    return 'noop'\n",
                    "timeout", lambda r: 0 <= r.ticks < 50),
    # huge and many error messages stay bounded
    "huge_message": ("def policy(s):\n    raise ValueError('x' * 10 ** 7)\n", None,
                     lambda r: r.fallbacks == 50 and len(r.errors) == 1
                     and len(r.errors[0]["message"]) < 1_000 and "characters cut" in r.errors[0]["message"]),
    "huge_tuple_message": ("def policy(s):\n    raise ValueError(*range(10 ** 5))\n", None,
                           lambda r: len(r.errors[0]["message"]) < 1_000),
    "many_messages": ("T = [0]\ndef policy(s):\n    T[0] += 1\n    raise ValueError('call ' + str(T[0]))\n", None,
                      lambda r: len(r.errors) == 6 and r.errors[-1]["kind"] == "more"
                      and r.errors[-1]["count"] == 45 and "45 other" in r.errors[-1]["message"]),
    "huge_return": ("def policy(s):\n    return 'x' * 10 ** 7\n", None,
                    lambda r: r.fallbacks == 50 and len(r.errors[0]["message"]) < 1_000),
    # a decision that never returns ends the episode at the per-decision watchdog
    "stuck_decision": ("def policy(s):\n    if s['player'][0][0] < 50:\n        while True:\n            pass\n"
                       "    return 'left'\n", "slow", lambda r: r.ticks == 1 and "decision" in r.stopped["message"]),
    # class patching lasts only as long as the program's own child
    "patches_object_api": ("def policy(s):\n    o = objects(s)\n    type(o).get = lambda self, k: None\n    return 'noop'\n",
                           None, lambda r: r.fallbacks == 0),
    "patches_env_state": ("def policy(s):\n    s['score'][0] = 10 ** 9\n    return 'noop'\n", None,
                          lambda r: r.score < 10 ** 9),
    "module_recursion_probe": ("def depth(n):\n    try:\n        return depth(n + 1)\n    except RecursionError:\n        return n\n"
                               "D = depth(0)\nwhile D < 1500:\n    pass\ndef policy(s):\n    return 'noop'\n",
                               None, lambda r: r.fallbacks == 0),
}


def _no_children_left():
    try:
        os.waitpid(-1, os.WNOHANG)
    except ChildProcessError:      # no child process at all: every sandbox child was reaped
        return True
    return False


@pytest.mark.parametrize("name", sorted(RUNTIME))
def test_runtime_misbehaviour_is_contained(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    modules_before = set(sys.modules)
    source, kind, ok = RUNTIME[name]
    rec = play_contained(source, TinyEnv, seed=3, fallback="noop", limits=FAST)
    assert rec.wall_s < FAST.time_s + FAST.grace_s + 2      # bounded time
    if kind is None and ok is None:                     # either stopped or errored: just contained
        assert rec.stopped is not None
    elif kind is None:
        assert rec.stopped is None, rec.stopped
        assert rec.ticks == 50
    else:
        assert rec.stopped["kind"] == kind, rec.stopped
        assert rec.stopped["message"]                # explained
    if ok is not None:
        assert ok(rec), {k: getattr(rec, k) for k in ("ticks", "fallbacks", "errors", "stopped")}
    # nothing left behind: no files, parent's math intact, no new modules, no zombie children
    assert list(tmp_path.iterdir()) == []
    assert math.pi == 3.141592653589793 and callable(math.sqrt)
    assert set(sys.modules) - modules_before <= {"c2c.schema"}
    assert _no_children_left()


def test_module_level_bombs_are_contained_at_load():
    for source, words in [("while True:\n    pass\ndef policy(s):\n    return 'noop'\n", "TimeUp"),
                          ("X = [0] * (10 ** 10)\ndef policy(s):\n    return 'noop'\n", "MemoryError"),
                          ("X = 1 / 0\ndef policy(s):\n    return 'noop'\n", "ZeroDivisionError")]:
        with pytest.raises(ProgramError) as e:
            sandbox.trial(source, limits=sandbox.Limits(time_s=1.0, memory_mb=256, grace_s=1.0))
        assert words in str(e.value)


def test_first_call_crash_is_caught_at_load_with_a_sample_state():
    src = "def policy(s):\n    return s['paddle'][0]\n"
    with pytest.raises(ProgramError, match="KeyError: 'paddle'"):
        sandbox.trial(src, sample_args=(TinyEnv().reset(seed=0)[0],))


def test_the_run_goes_on_after_every_hostile_program():
    sources = [s for s, *_ in RUNTIME.values() if "10 ** 10" not in s and "True" not in s]
    for src in sources:
        play_contained(src, TinyEnv, seed=1, fallback="noop", limits=FAST)
    good = "def policy(s):\n    o = objects(s)\n    b, p = o.get('ball'), o.get('player')\n" \
           "    return 'right' if b.x > p.x + 1 else ('left' if b.x < p.x - 1 else 'noop')\n"
    rec = play_contained(good, TinyEnv, seed=1, fallback="noop", limits=FAST)
    assert rec.stopped is None and rec.fallbacks == 0 and rec.score > 25
    assert len(RUNTIME) + len(REJECTED) + len(PARSER_BOMBS) >= 60
