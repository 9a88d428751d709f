"""Long commands show what they do, how far they are and what is left on stderr, on a terminal only."""

from __future__ import annotations

import io
import json
import os
import pty
import subprocess
import sys

import pytest

from rbsteer import progress

pytestmark = pytest.mark.c


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_the_line_says_the_step_how_far_and_what_is_left():
    out, clock = io.StringIO(), _Clock()
    p = progress.Progress(4, "bench", out, tty=True, clock=clock)
    p.step("first")
    clock.t = 10.0
    p.step("second", weight=3)
    assert "bench [25% done] second; 10 s so far, about 30 s left" in out.getvalue()
    p.close()
    assert out.getvalue().endswith("\r")


def test_steps_inside_a_step_are_its_parts():
    out = io.StringIO()
    with progress.steps(2, "bench", out, tty=True):
        progress.step("nmpc")
        with progress.steps(4, "mintime"):
            progress.step("guess 1")
            progress.step("guess 2")
            progress.part(0.5, "half way")
    text = out.getvalue()
    assert "bench [12% done] nmpc: guess 2;" in text and "bench [19% done] nmpc: guess 2: half way;" in text


def test_nothing_is_written_where_stderr_is_not_a_terminal():
    out = io.StringIO()  # not a terminal
    with progress.steps(2, "bench", out):
        progress.step("one")
        progress.part(0.5, "half")
    assert out.getvalue() == ""


def _bench(stderr):
    args = [sys.executable, "-m", "rbsteer.cli", "bench", "--design", "smooth-steering", "--calls", "200", "--runs",
            "1", "--no-callgrind", "--latency-runs", "0", "--campaign-runs", "0", "--flight-runs", "0",
            "--fuzz-seconds", "0", "--drift-steps", "0", "--json"]
    return subprocess.run(args, stdout=subprocess.PIPE, stderr=stderr, text=True, check=True)


def test_bench_on_a_terminal_shows_progress_and_prints_the_same_json():
    leader, follower = pty.openpty()
    try:
        out = _bench(follower).stdout
        os.close(follower)
        follower = None
        seen = b""
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal's other end is closed: all is read
                break
            if not chunk:
                break
            seen += chunk
    finally:
        os.close(leader)
        if follower is not None:
            os.close(follower)
    assert b"bench [0% done] results (1 design): building, checking and counting 2 programs;" in seen, seen
    assert b"results (1 design): timing smooth-steering, euler;" in seen and b"so far" in seen
    piped = _bench(subprocess.PIPE)
    assert piped.stderr == ""  # not a terminal: nothing
    plain = json.loads(piped.stdout)
    assert json.loads(out).keys() == plain.keys() and plain["quick"] is False
    assert [r["design"] for r in json.loads(out)["results"]] == [r["design"] for r in plain["results"]]


def test_the_line_fits_the_terminal_so_it_can_be_redrawn_in_place():
    import fcntl
    import struct
    import termios

    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 40, 0, 0))
    with os.fdopen(follower, "w", encoding="utf-8") as stream:
        p = progress.Progress(2, "bench", stream)
        p.step("a step whose label is far longer than the forty columns of this terminal")
        p.close()
        lines = os.read(leader, 4096).decode().replace("\r\n", "\r").split("\r")
    os.close(leader)
    assert p.tty and max(len(line) for line in lines) < 40


def test_a_forked_worker_draws_nothing_on_the_terminal():
    """Work run on the cores (`design.parallel`) says its steps in forked processes that share the terminal:
    only the command's process draws the line."""
    from design.parallel import ordered_map

    def worker():
        progress.step("said in a worker")
        with progress.steps(2, "a line of its own"):
            progress.step("its step")
        return os.getpid()

    read, write = os.pipe()
    stream = os.fdopen(write, "w")
    try:
        with progress.steps(2, "bench", stream, tty=True):
            progress.step("in the command")
            pids = ordered_map([worker, worker], jobs=2)
    finally:
        stream.close()
    with os.fdopen(read, "rb") as fh:
        seen = fh.read()
    assert os.getpid() not in pids and b"bench [0% done] in the command" in seen
    assert b"said in a worker" not in seen and b"a line of its own" not in seen and b"its step" not in seen
