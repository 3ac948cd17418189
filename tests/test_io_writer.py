"""The one atomic writer (dmfb.io.atomic_output), check_output_path, signals and progress."""

from __future__ import annotations

import io
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time

import pytest

from dmfb.errors import InputError, Terminated
from dmfb.io import atomic_output, atomic_write_text, check_output_path
from dmfb.progress import progress


def test_writes_through_a_symlink_and_keeps_it(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.txt", "real.txt"]


def test_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.txt"
    link.symlink_to(tmp_path / "target.txt")
    atomic_write_text(link, "x")
    assert link.is_symlink() and (tmp_path / "target.txt").read_text() == "x"


def test_writes_through_special_files(tmp_path):
    atomic_write_text(os.devnull, "discarded")
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    atomic_write_text(fifo, "through the pipe")
    out, _ = reader.communicate(timeout=10)
    assert out == b"through the pipe" and stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_keeps_the_mode_of_an_existing_file(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    path.chmod(0o640)
    atomic_write_text(path, "new")
    assert stat.S_IMODE(path.stat().st_mode) == 0o640 and path.read_text() == "new"


@pytest.mark.parametrize("exc", [KeyboardInterrupt, Terminated, RuntimeError])
def test_no_partial_or_temp_file_on_error(tmp_path, exc):
    path = tmp_path / "out.png"
    path.write_text("old")
    with pytest.raises(exc), atomic_output(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write("half")
        raise exc()
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["out.png"]
    fresh = tmp_path / "new.png"
    with pytest.raises(exc), atomic_output(fresh) as tmp:
        raise exc()
    assert os.listdir(tmp_path) == ["out.png"]


def test_refuses_a_directory(tmp_path):
    with pytest.raises(InputError, match="is a directory"):
        atomic_write_text(tmp_path, "x")
    with pytest.raises(InputError, match="is a directory"):
        check_output_path(tmp_path)
    with pytest.raises(InputError, match="is a directory"):
        check_output_path(f"{tmp_path}/new/")


def test_check_output_path(tmp_path):
    assert check_output_path(tmp_path / "a.PNG", (".png",)) == tmp_path / "a.PNG"
    with pytest.raises(InputError, match=r"unsupported extension '\.txt': use one of \.png"):
        check_output_path(tmp_path / "a.txt", (".png", ".svg"))
    with pytest.raises(InputError, match="unsupported extension '\\(none\\)'"):
        check_output_path(tmp_path / "a", (".png",))
    with pytest.raises(InputError, match="no such directory") as err:
        check_output_path(tmp_path / "missing" / "a.png", (".png",))
    assert err.value.file == str(tmp_path / "missing" / "a.png")
    with pytest.raises(InputError, match="empty output file name"):
        check_output_path("")
    check_output_path(os.devnull, (".png",))  # a special file needs no extension
    assert os.listdir(tmp_path) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_check_output_path_unwritable(tmp_path):  # pragma: no cover - not run as root
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(InputError, match="permission denied"):
        check_output_path(locked / "a.png")


_CHILD = textwrap.dedent("""
    import sys, time
    import dmfb.cli as cli
    from dmfb.io import atomic_output

    def slow(args):
        mode = sys.argv[2]
        with atomic_output(sys.argv[1]) as tmp:
            open(tmp, "w").write("half")
            print("ready", flush=True)
            if mode == "plain":
                time.sleep(30)
            for _ in range(300):  # a library that swallows the interrupt and goes on
                try:
                    time.sleep(0.1)
                    if mode == "swallow":
                        break
                except KeyboardInterrupt:
                    if mode == "swallow":
                        break
        return 0

    def register(sub):
        sub.add_parser("slow").set_defaults(func=slow)

    import types
    sys.modules["dmfb.commands.slow"] = types.SimpleNamespace(register=register)
    cli.COMMANDS = ("slow",)
    sys.exit(cli.main(["slow"]))
""")


@pytest.mark.parametrize(("sig", "code", "mode"), [
    (signal.SIGTERM, 143, "plain"), (signal.SIGINT, 130, "plain"),
    (signal.SIGINT, 130, "swallow"),  # the command ends normally: still 130, no file
    (signal.SIGTERM, 143, "hang"),  # it never ends: the last-resort timer ends it
])
def test_signal_ends_a_command_cleanly(tmp_path, sig, code, mode):
    target = tmp_path / "out.txt"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(target), mode],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    start = time.monotonic()
    child.send_signal(sig)
    _, err = child.communicate(timeout=20)
    assert time.monotonic() - start < 6
    assert child.returncode == code
    assert err.strip() == "dmfb slow: interrupted"
    assert os.listdir(tmp_path) == []


def test_progress_draws_only_when_enabled_and_erases():
    out = io.StringIO()
    with progress(2, "routing", stream=out, enabled=True, delay=0) as p:
        p.advance(note="subproblem 1")
        p.failed()
        p.advance(note="subproblem 2")
    text = out.getvalue()
    assert "2/2, 1 failed  subproblem 2" in text and text.endswith("\r")
    quiet = io.StringIO()
    with progress(2, "routing", stream=quiet, enabled=False) as p:
        p.advance()
    assert quiet.getvalue() == "" and p.done == 1
    late = io.StringIO()
    with progress(None, "iterations", stream=late, enabled=True, delay=60) as p:
        p.advance()
    assert late.getvalue() == ""  # shorter than the delay: nothing at all
