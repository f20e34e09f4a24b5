"""No process outlives its owner: ``kill -9`` of ``stiffflop reproduce`` (the driver alone, not
its process group) ends its pool workers and its local Ray, all of it, within seconds; so
does the death of a script that owns a bare ``RolloutPool``; and Ctrl-C under a local Ray
exits at once, on one line, leaving nothing running.

Processes are followed through Linux /proc: the owner's descendants are listed while it
lives (pid and start time, so that a reused pid is not taken for a survivor), then watched
after it died.  Every test kills what it started, survivors included, whatever its outcome.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
POOL_WORKER = (b"from multiprocessing.spawn import",)  # a spawned worker's command line
RAY_WORKER = (b"ray::IDLE", b"ray::_rollout")  # Ray titles a worker by its task
GRACE_S = 3.0  # "within seconds": measured 0.0-0.3 s (PDEATHSIG, the Ray watchdog)

pytestmark = pytest.mark.skipif(
    not pathlib.Path("/proc/self/stat").is_file(), reason="needs Linux /proc"
)


def _table() -> dict[int, tuple[int, int, bytes]]:
    """pid -> (parent pid, start time, command line) of every living process (no zombies)."""
    table = {}
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            command = (entry / "cmdline").read_bytes()
        except OSError:  # ended meanwhile
            continue
        if fields[0] not in ("Z", "X"):  # a zombie is dead, waiting for its parent to reap it
            table[int(entry.name)] = (int(fields[1]), int(fields[19]), command)
    return table


def _descendants(root: int) -> dict[int, tuple[int, bytes]]:
    """pid -> (start time, command line) of ``root``'s living descendants."""
    table = _table()
    found = {}
    for pid in table:
        parent = pid
        while parent in table and parent > 1:
            parent = table[parent][0]
            if parent == root:
                found[pid] = table[pid][1:]
                break
    return found


def _alive(processes: dict[int, tuple[int, bytes]]) -> dict[int, tuple[int, bytes]]:
    table = _table()
    return {p: v for p, v in processes.items() if p in table and table[p][1] == v[0]}


def _gone_within(processes: dict, seconds: float) -> dict:
    """Those of ``processes`` still alive after ``seconds`` (or none, as soon as none is)."""
    deadline = time.monotonic() + seconds
    while (alive := _alive(processes)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return alive


def _kill(processes: dict) -> None:
    for pid in _alive(processes):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


def _names(processes: dict) -> list[str]:
    return sorted(
        cmd.replace(b"\0", b" ").decode(errors="replace")[:90] for _, cmd in processes.values()
    )


def _reproduce(out: pathlib.Path, *args: str) -> subprocess.Popen:
    """The command, its stdout and stderr in files beside ``out``: a pipe would stay open,
    held by any survivor, and a read of it block the test."""
    options = ["--evaluator", "kinematic", "--runs", "2", "--iterations", "300", "--workers", "2"]
    command = [sys.executable, "-m", "stiffflop_sim.cli", "reproduce", "--out", str(out)]
    with open(f"{out}.stdout", "w") as stdout, open(f"{out}.stderr", "w") as stderr:
        return subprocess.Popen(
            [*command, *options, *args, "--no-video", "--quiet"],
            cwd=ROOT,
            stdout=stdout,
            stderr=stderr,
            start_new_session=True,  # its own process group: only the driver gets a signal
        )


def _stderr(out: pathlib.Path) -> str:
    return pathlib.Path(f"{out}.stderr").read_text()


def _wait_until_working(out: pathlib.Path, process: subprocess.Popen, workers: tuple) -> dict:
    """Wait for both runs' first checkpoints and two worker processes (a command line that
    holds one of ``workers``); returns the driver's descendants then."""
    deadline = time.monotonic() + 120
    while True:
        assert process.poll() is None, _stderr(out)
        found = _descendants(process.pid)
        busy = sum(any(w in cmd for w in workers) for _, cmd in found.values())
        if busy >= 2 and len(list((out / "checkpoints").glob("*_run*.json"))) >= 2:
            return found
        assert time.monotonic() < deadline, f"no two workers at work within 120 s: {found}"
        time.sleep(0.1)


def _end(process: subprocess.Popen, started: dict) -> None:
    """Kill whatever is left: the survivors, then the driver."""
    _kill(started)
    process.kill()
    process.wait(timeout=30)


@pytest.mark.parametrize(
    ("backend", "workers"),
    [("process", POOL_WORKER), ("ray", RAY_WORKER)],
    ids=["process-pool", "local-ray"],
)
def test_kill_9_of_the_driver_alone_ends_every_process_it_started(tmp_path, backend, workers):
    """The pool's workers (spawned: found by their command line) or the whole local Ray (its
    watchdog, head, GCS, raylet, agents and ``ray::`` workers) end with the driver.  Before:
    the pool's workers were still running 15 s later; the local Ray's agents and idle
    workers about a minute."""
    out = tmp_path / "run"
    process = _reproduce(out, "--backend", backend)
    started: dict = {}
    try:
        started = _wait_until_working(out, process, workers)
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=30)
        survivors = _gone_within(started, GRACE_S)
        assert not survivors, f"alive {GRACE_S} s after the driver's kill -9: {_names(survivors)}"
    finally:
        _end(process, started)


def test_ctrl_c_under_a_local_ray_stops_at_once_on_one_line_and_leaves_nothing(tmp_path):
    """The driver stops its tasks by shutting Ray down (no ``ray.cancel``: it races their
    completion and can abort Ray's core worker), and the local Ray's watchdog kills it all.
    Before: Ray's own ``ray.shutdown`` of the local cluster made the exit take ~2 s."""
    out = tmp_path / "run"
    process = _reproduce(out, "--backend", "ray")
    started: dict = {}
    try:
        started = _wait_until_working(out, process, RAY_WORKER)
        sent = time.monotonic()
        os.killpg(process.pid, signal.SIGINT)  # the terminal's Ctrl-C: the whole group
        process.wait(timeout=60)
        elapsed = time.monotonic() - sent
        stderr = _stderr(out)
        assert process.returncode == 130, stderr
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].endswith("continue with --resume"), stderr
        assert "interrupted (SIGINT) after" in lines[0]
        assert elapsed < 1.0, f"{elapsed:.2f} s from Ctrl-C to the exit"  # measured 0.4-0.5 s
        survivors = _gone_within(started, GRACE_S)
        assert not survivors, f"alive {GRACE_S} s after the exit: {_names(survivors)}"
    finally:
        _end(process, started)


# A script that owns a bare pool: it starts the pool from the main thread or from a thread
# that then ends, checks that the workers outlived that thread, writes their pids (into the
# file argv[2], whole: renamed into place), and waits.
OWNER = """
import os, sys, threading, time
import numpy as np
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import KinematicEvaluator
from stiffflop_learning.experiment.rollouts.pool import RolloutPool

demo = task.demonstration()
pool = RolloutPool(demo.decoder, KinematicEvaluator(demo.goal, ExperimentConfig()), workers=2)

def use() -> None:
    pool.start()
    pool.map([demo.policy] * 4)

if sys.argv[1] == "thread":
    helper = threading.Thread(target=use)
    helper.start()
    helper.join()
    time.sleep(1.0)  # a worker killed when the thread that started it ended would be gone
    assert all(p.is_alive() for p in pool._executor._processes.values())
else:
    use()
with open(sys.argv[2] + ".tmp", "w") as pids:
    pids.write(" ".join(map(str, pool.worker_pids())))
os.replace(sys.argv[2] + ".tmp", sys.argv[2])
time.sleep(600)
"""


@pytest.mark.parametrize(
    ("where", "sig"),
    [("main", signal.SIGTERM), ("thread", signal.SIGKILL)],
    ids=["main-thread-SIGTERM", "helper-thread-SIGKILL"],
)
def test_a_bare_pool_s_workers_end_when_their_owner_is_killed(tmp_path, where, sig):
    """Its owner dies of SIGTERM's default action or of SIGKILL: no handler runs, no pool is
    closed.  A pool started from the main thread relies on PR_SET_PDEATHSIG; one started
    from a thread that has ended (where PDEATHSIG would have killed the workers with that
    thread: they must still be alive) on the workers' watch of their parent.  Before: they
    kept polling their queue (seen for an hour)."""
    pids_file = tmp_path / "pids"
    with open(tmp_path / "stderr", "w") as stderr:
        owner = subprocess.Popen(
            [sys.executable, "-c", OWNER, where, str(pids_file)],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            start_new_session=True,
        )
    started: dict = {}
    try:
        deadline = time.monotonic() + 120
        while not pids_file.is_file():
            assert owner.poll() is None, (tmp_path / "stderr").read_text()
            assert time.monotonic() < deadline, "no workers within 120 s"
            time.sleep(0.1)
        started = _descendants(owner.pid)
        pids = {int(p) for p in pids_file.read_text().split()}
        assert len(pids) == 2 and pids <= set(started), (pids, started)
        os.kill(owner.pid, sig)
        owner.wait(timeout=30)
        survivors = _gone_within(started, GRACE_S)
        assert not survivors, f"alive {GRACE_S} s after their owner's death: {_names(survivors)}"
    finally:
        _end(owner, started)
