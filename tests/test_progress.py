"""Progress bars: shown on a terminal's stderr, absent from pipes and logs (whose output stays as it was)."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import struct
import subprocess
import sys
import termios

import pytest

from sb3_span.envs.progress import counter, progress

PLAN = [sys.executable, "-m", "sb3_span.envs.planner_cli", "--env", "SpanHourglass-v0", "--gaps", "8", "9"]


def run_with_stderr_on_a_terminal(argv: list[str]) -> tuple[str, str]:
    """Run ``argv`` with stderr on a pseudo-terminal; :return: (stdout, what the terminal showed)."""
    leader, follower = pty.openpty()
    # a new pseudo-terminal is 0 columns wide, where tqdm draws nothing: give it a real terminal's 24 x 100
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=follower, text=True)
    os.close(follower)
    shown = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        shown += chunk
    stdout = proc.stdout.read() if proc.stdout else ""
    proc.wait(timeout=120)
    os.close(leader)
    return stdout, shown.decode(errors="replace")


def test_the_planner_shows_its_search_on_a_terminal_only():
    stdout, shown = run_with_stderr_on_a_terminal(PLAN)
    # gap 9 searches 461 nodes (docs/planner_results/SpanHourglass-v0/table.md): the bar counts them in hundreds
    assert "sb3-span-plan: gap 9" in shown and "400node" in shown.replace(" ", "")
    piped = subprocess.run(PLAN, capture_output=True, text=True, timeout=120)
    assert piped.returncode == 0 and piped.stderr == ""
    assert untimed(piped.stdout) == untimed(stdout)  # the JSON lines are the same either way, clock times aside
    assert [r["gap"] for r in untimed(stdout)] == [8, 9]


def untimed(stdout: str) -> list[dict]:
    return [{k: v for k, v in json.loads(line).items() if not k.endswith("_s")} for line in stdout.splitlines()]


@pytest.mark.parametrize("items", [[3, 1, 2], range(4), []])
def test_outside_a_terminal_progress_passes_items_through_and_counter_is_off(items, capsys):
    assert list(progress(items, "x")) == list(items)
    assert counter("x", "node") is None
    assert capsys.readouterr().err == ""
