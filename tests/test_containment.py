"""The operating system's layers of containment, the CLI path a user takes, and interrupts.

The static check is the first wall; these tests assume it has fallen. Each
"escape" below is trusted test code run as the target of a contained child, so
it can call what no program can reach (``os``, ``socket``), and shows that the
layer under the check still holds. Every layer is asserted on this machine.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from c2c import cli, refit, sandbox
from c2c.discrete import Config, Revision
from c2c.llm import LLM, CassetteStore
from c2c.parallel import SerialExecutor
from conftest import TinyEnv
from test_discrete import Script
from test_hostile import REJECTED, RUNTIME

ROOT = Path(__file__).resolve().parents[1]
ROOTED = os.geteuid() == 0


def contained(fn, *args, time_s=10.0):
    out = sandbox.run(fn, *args, limits=sandbox.Limits(time_s=time_s, grace_s=1.0))
    assert out.ok, out.error
    return out.value


def test_every_layer_is_on_here():
    report = sandbox.layers()
    assert report["layers"], report
    off = {k: v for k, v in report["layers"].items() if v != "on"}
    expected_off = {} if ROOTED else {"no privileges (nobody)"}
    assert set(off) <= set(expected_off), off
    probe = report["probe"]
    assert probe["network"].startswith("unreachable") and probe["fork"].startswith("refused")
    assert probe["write"].startswith("refused")


def test_no_network():
    def connect():
        import socket
        with socket.socket() as s:
            s.settimeout(0.5)
            try:
                s.connect(("127.0.0.1", 22))
            except OSError as e:
                return e.errno
        return 0
    import socket  # noqa: F401  (the child cannot import after dropping privileges)
    import errno
    assert contained(connect) == errno.ENETUNREACH          # not even loopback is up


def test_no_new_processes_or_threads():
    def spawn():
        import threading
        out = []
        try:
            pid = os.fork()
            if pid == 0:
                os._exit(0)
            out.append("forked")
        except OSError as e:
            out.append(e.strerror)
        try:
            threading.Thread(target=lambda: None).start()
            out.append("thread")
        except RuntimeError as e:
            out.append(str(e))
        return out
    import threading  # noqa: F401
    forked, thread = contained(spawn)
    assert forked != "forked" and thread != "thread"


def test_no_file_writes_anywhere(tmp_path):
    target = tmp_path / "pwned"

    def write():
        results = {}
        for path in ("here.txt", str(target), "/tmp/c2c-pwned.txt"):
            try:
                with open(path, "w") as f:
                    f.write("x" * 100)
                    f.flush()
                results[path] = "written"
            except OSError as e:
                results[path] = e.strerror
        results["cwd"] = os.getcwd()
        return results
    out = contained(write)
    assert all(v != "written" for k, v in out.items() if k != "cwd"), out
    assert not target.exists() and not Path("/tmp/c2c-pwned.txt").is_file() or Path("/tmp/c2c-pwned.txt").stat().st_size == 0
    assert not Path(out["cwd"]).exists()                   # the scratch folder is gone afterwards
    Path("/tmp/c2c-pwned.txt").unlink(missing_ok=True)


def test_inherited_descriptors_are_closed(tmp_path):
    secret = open(tmp_path / "host.log", "w")               # a descriptor the host holds open
    read_end, write_end = os.pipe()

    def scribble(fds):
        hit = []
        for fd in fds:
            try:
                os.write(fd, b"pwned")
                hit.append(fd)
            except OSError:
                pass
        return hit
    try:
        assert contained(scribble, [secret.fileno(), write_end, 1, 2]) == [1, 2]   # only /dev/null
    finally:
        secret.close()
        os.close(read_end)
        os.close(write_end)
    assert (tmp_path / "host.log").read_text() == ""


@pytest.mark.skipif(not ROOTED, reason="privileges are dropped only when started as root")
def test_privileges_are_dropped():
    def who():
        try:
            os.kill(os.getppid(), 0)                       # may it signal the host?
            signalled = True
        except PermissionError:
            signalled = False
        return [os.getuid(), os.geteuid(), os.getgid(), os.getgroups(), signalled]
    assert contained(who) == [sandbox.NOBODY, sandbox.NOBODY, sandbox.NOBODY, [], False]


def test_the_child_dies_with_its_parent(tmp_path):
    """A host killed outright (SIGKILL: no cleanup runs) leaves no child behind."""
    marker = tmp_path / "pid"
    script = textwrap.dedent(f"""
        import os, sys, time
        sys.path.insert(0, {str(ROOT)!r})
        from c2c import sandbox
        def forever(path):
            import time
            while True:
                time.sleep(0.05)
        sandbox.run(forever, {str(marker)!r}, limits=sandbox.Limits(time_s=60))
    """)
    host = subprocess.Popen([sys.executable, "-c", script])
    child = _wait_for_child(host.pid)
    host.kill()
    host.wait()
    assert _gone(child, within_s=2.0)


def _wait_for_child(pid: int, timeout_s: float = 20.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    stat = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(stat[1]) == pid:
                    return int(entry)
        time.sleep(0.05)
    raise AssertionError(f"process {pid} started no child within {timeout_s} s")


def _gone(pid: int, within_s: float) -> bool:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state == "Z":
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_ends_the_running_child_within_a_second(tmp_path, signum):
    program = tmp_path / "stuck.py"
    program.write_text("def policy(s):\n    while True:\n        pass\n")
    # A job started in the background (nohup, `cmd &`) inherits SIGINT ignored, and Python then
    # keeps it ignored: start the host as a terminal would, with SIGINT at its default.
    host = subprocess.Popen([sys.executable, "-m", "c2c", "eval", str(program), "--env", "flappy",
                             "--time-limit", "120"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    child = _wait_for_child(host.pid)
    time.sleep(0.3)
    sent = time.monotonic()
    host.send_signal(signum)
    out, err = host.communicate(timeout=10)
    took = time.monotonic() - sent
    assert took < 1.5, took
    assert host.returncode == 130, (out, err)
    assert "interrupted" in err
    assert _gone(child, within_s=0.5)
    assert list(tmp_path.iterdir()) == [program]


def test_serial_refit_rollouts_are_contained_too():
    bomb = "def policy(s):\n    hoard = []\n    while True:\n        hoard.append([0] * 1000000)\n"
    r = SerialExecutor().map(refit.survival, [(bomb, None, 100, 5.0)])[0]
    assert r["ticks"] == 0 and r["end"] in ("memory", "timeout", "slow") and r["error"]


def test_a_patched_class_never_reaches_the_next_program():
    from c2c.rollout import play_contained
    from c2c.schema import objects
    patch = "def policy(s):\n    type(objects(s)).get = lambda self, k: None\n    return 'noop'\n"
    honest = "def policy(s):\n    return 'right' if objects(s).get('ball') is not None else 'left'\n"
    limits = sandbox.Limits(time_s=10)
    play_contained(patch, TinyEnv, seed=0, fallback="noop", limits=limits)
    rec = play_contained(honest, TinyEnv, seed=0, fallback="noop", limits=limits)
    assert rec.last[-1]["action"] == "right"
    assert objects({"ball": [[1, 2]]}).get("ball") is not None        # the host's class is untouched


def test_a_killed_episode_is_an_episode_of_the_run(tmp_path):
    swallow = ("```python\nCALLS = [0]\ndef policy(s):\n    CALLS[0] += 1\n    while CALLS[0] > 1:\n        try:\n"
               "            while True:\n                pass\n        except BaseException:\n            pass\n"
               "    return 'noop'\n```")      # passes its one trial call, then never lets go
    good = "```python\ndef policy(s):\n    return 'noop'\n```"
    config = Config(game="tiny", episodes=2, seed=7, time_limit_s=2.0)
    llm = LLM("record", CassetteStore(tmp_path / "cassettes"), Script([swallow, good]))
    rec = Revision(config, llm, tmp_path / "run", env_factory=lambda: TinyEnv(30), progress=False).run()
    first, second = rec.episodes
    assert first["stopped"]["kind"] in ("killed", "slow") and first["end"] is None
    assert second["stopped"] is None and rec["status"] == "complete"


# -- the CLI path a user takes: c2c eval PROGRAM --env flappy ---------------------------

@pytest.mark.parametrize("name", sorted(REJECTED))
def test_rejected_programs_through_the_cli(name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    program = tmp_path / "controller.py"
    program.write_text(REJECTED[name][0])
    assert cli.main(["eval", str(program), "--env", "flappy"]) == 2
    err = capsys.readouterr().err
    assert REJECTED[name][1] in err and len(err) < 5_000
    assert list(tmp_path.iterdir()) == [program]


@pytest.mark.parametrize("name", sorted(RUNTIME))
def test_misbehaving_programs_through_the_cli(name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    program = tmp_path / "controller.py"
    program.write_text(RUNTIME[name][0])
    t0 = time.monotonic()
    code = cli.main(["eval", str(program), "--env", "flappy", "--time-limit", "2"])
    assert time.monotonic() - t0 < 2 + sandbox.GRACE_S + 3
    out = capsys.readouterr()
    assert code in (0, 2), out
    assert len(out.out) + len(out.err) < 10_000                    # bounded, whatever the program said
    assert list(tmp_path.iterdir()) == [program]


def test_a_pool_closed_at_once_never_hangs_under_c2cs_sigterm_handler():
    """c2c's command turns SIGTERM into KeyboardInterrupt; a worker forked with that handler and
    terminated before its initializer ran could swallow the signal and leave close() waiting."""
    code = textwrap.dedent("""
        import signal
        from c2c import cli, parallel
        signal.signal(signal.SIGTERM, cli._terminate)
        for _ in range(40):
            parallel.ProcessExecutor(2).close()
        print("closed 40")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "closed 40", out.stderr[-2000:]
