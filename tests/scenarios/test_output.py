"""Output folders: checked and locked before work, published whole, left as they were on failure."""

import json
import os
import subprocess
import sys

import pytest

from scenarios import cli
from scenarios.output import (
    MARKER,
    OutputError,
    check_output,
    check_output_file,
    claim_output,
    write_json,
)


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _previous_output(folder):
    folder.mkdir(parents=True)
    (folder / MARKER).write_text("{}")
    (folder / "metrics.json").write_text('{"old": true}')
    (folder / "grid_07.png").write_text("old")
    return _tree(folder)


def test_publish_replaces_the_previous_output_whole(tmp_path):
    target = tmp_path / "out" / "run"
    _previous_output(target)
    with claim_output(target, "run") as claim:
        assert claim.staging.parent == target.parent and claim.staging.is_dir()
        (claim.staging / "metrics.json").write_text('{"new": true}')
        assert json.loads((target / "metrics.json").read_text()) == {"old": True}  # not yet
        claim.publish()
    assert _tree(target) == sorted([MARKER, "metrics.json"])  # the old grid_07 is gone
    assert json.loads((target / "metrics.json").read_text()) == {"new": True}
    assert json.loads((target / MARKER).read_text())["command"] == "run"
    assert _tree(tmp_path / "out") == ["run"] + [
        f"run/{n}" for n in sorted([MARKER, "metrics.json"])
    ]


@pytest.mark.parametrize("interrupt", [RuntimeError("boom"), KeyboardInterrupt()])
def test_a_failure_before_publishing_leaves_the_folder_as_it_was(tmp_path, interrupt):
    target = tmp_path / "run"
    before = _previous_output(target)
    with pytest.raises(type(interrupt)), claim_output(target, "run") as claim:
        (claim.staging / "metrics.json").write_text("half")
        raise interrupt
    assert _tree(target) == before
    assert (target / "metrics.json").read_text() == '{"old": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging, no lock


def test_a_new_folder_that_fails_is_never_created(tmp_path):
    with pytest.raises(RuntimeError), claim_output(tmp_path / "new", "run"):
        raise RuntimeError
    assert list(tmp_path.iterdir()) == []


def test_a_second_command_into_the_same_folder_is_refused_with_the_first_ones_pid(tmp_path):
    target = tmp_path / "run"
    code = (
        f"from scenarios.output import claim_output\nwith claim_output({str(target)!r}, 'x'): pass"
    )
    with claim_output(target, "run") as first:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert done.returncode != 0
        assert f"another firebench command (pid {os.getpid()})" in done.stderr
        first.publish()
    assert target.is_dir()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr  # released


def test_a_stale_lock_is_taken_over(tmp_path):
    target = tmp_path / "run"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True
    )
    pid = int(dead.stdout)
    with claim_output(target, "run") as claim:
        lock = claim.lock
    lock.write_text(str(pid))  # a lock left by a process that has exited
    with claim_output(target, "run") as claim:
        claim.publish()
    assert not lock.exists()


def test_folders_that_cannot_be_outputs_are_named(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is a file"):
        check_output(tmp_path / "f")
    with pytest.raises(OutputError, match="is a file, so no folder"):
        check_output(tmp_path / "f" / "sub")
    with pytest.raises(OutputError, match="more than the file system's"):
        check_output(tmp_path / ("n" * 300))
    with pytest.raises(OutputError, match="a path longer than"):
        check_output(tmp_path / "/".join(["d" * 200] * 30))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    with pytest.raises(OutputError, match=r"files firebench did not write.*thesis\.tex"):
        check_output(mine)
    (tmp_path / "empty").mkdir()
    assert check_output(tmp_path / "empty") == tmp_path / "empty"
    with pytest.raises(OutputError, match="empty path"):
        check_output("")


def test_a_parent_that_refuses_writes_is_named_before_work(tmp_path, monkeypatch):
    """Read-only folders cannot be made for root (who runs CI), so the refusal is injected
    where the file system would give it: creating the lock file."""
    import errno

    real_open = os.open

    def refusing(path, flags, *a):
        if str(path).endswith(".firebench.lock"):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_open(path, flags, *a)

    monkeypatch.setattr(os, "open", refusing)
    with pytest.raises(OutputError, match=r"cannot lock in .*Permission denied"):
        with claim_output(tmp_path / "run", "run"):
            raise AssertionError("work started")
    assert list(tmp_path.iterdir()) == []


def test_output_files_are_checked(tmp_path):
    with pytest.raises(OutputError, match=r"--json .*is a folder"):
        check_output_file(tmp_path, "--json")
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is a file, so no folder"):
        check_output_file(tmp_path / "f" / "b.json", "--json")
    assert check_output_file(tmp_path / "a" / "b.json", "--json") == tmp_path / "a" / "b.json"


def test_write_json_is_atomic_and_leaves_no_temporary_file(tmp_path):
    write_json(tmp_path / "m.json", {"a": 1})
    assert json.loads((tmp_path / "m.json").read_text()) == {"a": 1}
    with pytest.raises(ValueError):
        write_json(tmp_path / "m.json", {"a": float("nan")})
    assert json.loads((tmp_path / "m.json").read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


# ------------------------------------------------------------------- through the command line


def test_run_refuses_a_bad_out_before_simulating(tmp_path, monkeypatch, capsys):
    import scenarios.runner as runner

    def never(*a, **k):
        raise AssertionError("the simulation started")

    monkeypatch.setattr(runner, "run_scenario", never)
    (tmp_path / "f").write_text("x")
    assert (
        cli.main(["run", "lossy_network", "--quick", "--quiet", "--out", str(tmp_path / "f")]) == 2
    )
    err = capsys.readouterr().err
    assert "--out" in err and "is a file" in err


def test_an_interrupted_run_leaves_out_as_it_was(tmp_path, monkeypatch, capsys):
    import scenarios.runner as runner

    def interrupted(s, out, **k):
        (out / "grid_00.png").write_text("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_scenario", interrupted)
    target = tmp_path / "run"
    before = _previous_output(target)
    assert cli.main(["run", "lossy_network", "--quick", "--quiet", "--out", str(target)]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err
    assert _tree(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize(("signum", "code"), [(2, 130), (15, 143)])
def test_a_signal_mid_run_exits_cleanly_and_leaves_out_as_it_was(tmp_path, signum, code):
    """A real run, interrupted once its staging folder exists (the simulation under way)."""
    import signal
    import time

    target = tmp_path / "run"
    before = _previous_output(target)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "scenarios.cli",
            "run",
            "lossy_network",
            "--quick",
            "--quiet",
            "--out",
            str(target),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        # a shell's background job inherits SIGINT ignored, and Python then never raises
        # KeyboardInterrupt: give the child the default disposition, as a terminal would
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".firebench-staging-*")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run never started"
        time.sleep(0.05)
    time.sleep(1.0)  # inside the simulation
    proc.send_signal(signal.Signals(signum))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err and ("interrupted" in err or "terminated" in err), err
    assert _tree(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging, no lock


def test_a_folder_filled_while_the_command_ran_is_refused_not_removed(tmp_path):
    target = tmp_path / "run"
    with claim_output(target, "run") as claim:
        target.mkdir()
        (target / "my_notes.txt").write_text("mine")
        (claim.staging / "metrics.json").write_text("{}")
        with pytest.raises(OutputError, match="files firebench did not write"):
            claim.publish()
    assert _tree(target) == ["my_notes.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_symbolic_link_as_out_is_refused(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    for name in ("link", "dangling"):
        with pytest.raises(OutputError, match="symbolic link"):
            check_output(tmp_path / name)


_RACER = """
import os, sys, time
from scenarios.output import claim_output, OutputError
target, log, until = sys.argv[1], sys.argv[2], float(sys.argv[3])
while time.time() < until:
    try:
        with claim_output(target, "x"):
            fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
            os.write(fd, f"+{os.getpid()}\\n".encode()); time.sleep(0.002)
            os.write(fd, f"-{os.getpid()}\\n".encode()); os.close(fd)
    except OutputError:
        pass
"""


def test_the_lock_admits_one_command_at_a_time(tmp_path):
    import time

    log = tmp_path / "log.txt"
    until = time.time() + 3.0
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _RACER, str(tmp_path / "run"), str(log), str(until)]
        )
        for _ in range(3)
    ]
    for p in procs:
        assert p.wait(timeout=60) == 0
    holders, entries = 0, 0
    for line in log.read_text().split():
        holders += 1 if line[0] == "+" else -1
        entries += line[0] == "+"
        assert holders in (0, 1), "two commands held the lock at once"
    assert entries >= 5  # the race was exercised (more under less load)


def test_planted_links_are_never_written_through(tmp_path):
    import hashlib

    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    digest = hashlib.sha256(b"run").hexdigest()[:16]
    (tmp_path / f".{digest}.firebench.lock").symlink_to(victim)
    with pytest.raises(OutputError, match="symbolic link"):
        with claim_output(tmp_path / "run", "run"):
            pass
    assert victim.read_text() == "precious"


def test_a_signal_during_publish_undoes_it(tmp_path, monkeypatch):
    import signal

    target = tmp_path / "run"
    before = _previous_output(target)
    real_rename = type(target).rename

    def rename_then_signal(self, dest):  # SIGINT arrives between the two renames
        out = real_rename(self, dest)
        if self == target:
            signal.raise_signal(signal.SIGINT)
        return out

    monkeypatch.setattr(type(target), "rename", rename_then_signal)
    # a background job inherits SIGINT ignored; a terminal gives Python's default handler
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), claim_output(target, "run") as claim:
            (claim.staging / "metrics.json").write_text('{"new": true}')
            claim.publish()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert _tree(target) == before
    assert (target / "metrics.json").read_text() == '{"old": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]

    # with SIGINT ignored (nohup), the signal cannot interrupt: the output is published
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with claim_output(target, "run") as claim:
            (claim.staging / "metrics.json").write_text('{"new": true}')
            claim.publish()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert (target / "metrics.json").read_text() == '{"new": true}'


def test_the_current_folder_is_never_an_output(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for path in (".", str(tmp_path), str(tmp_path.parent)):
        with pytest.raises(OutputError, match="the folder you are in"):
            check_output(path)


def test_a_signal_inside_a_ctypes_call_still_exits_as_the_signal(monkeypatch, capsys):
    """A SIGTERM landing in a ctypes call becomes that call's ArgumentError; a caller that
    turns it into another error (OpenGL unavailable) must not hide the signal."""
    import ctypes
    import signal

    from scenes.render import RenderingUnavailable

    class Arg:
        @classmethod
        def from_param(cls, value):
            os.kill(os.getpid(), signal.SIGTERM)  # the handler raises here, inside ctypes
            return value

    def calibrate(args):
        fn = ctypes.CDLL(None).abs
        fn.argtypes = [Arg]
        try:
            fn(1)
        except Exception as exc:  # as open_gl_context reports any failure of the GL stack
            raise RenderingUnavailable(f"OpenGL rendering is unavailable: {exc}") from None
        return 0

    monkeypatch.setattr(cli, "_calibrate", calibrate)
    assert cli.main(["calibrate", "--quick", "--quiet"]) == 143
    err = capsys.readouterr().err
    assert "terminated (SIGTERM)" in err and "unavailable" not in err
