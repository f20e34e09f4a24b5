"""``stiffflop reproduce --backend ray``: the numbers of the process pool (rollouts or whole runs
as Ray tasks), resume, clear refusals, Ctrl-C and SIGTERM.

One local Ray (2 CPUs, as on CI) serves every test of this module: a start costs seconds.
The interrupted run joins it through ``--address``, as it would join a cluster.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.outputs.report import numbers
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_learning.experiment.search.history import CHECKPOINT_DIR

ray = pytest.importorskip("ray")  # the dev extra installs it; CI runs these tests

ROOT = pathlib.Path(__file__).resolve().parents[2]
KINEMATIC = ExperimentConfig(runs=2, iterations=3, evaluator="kinematic", method="both")
# physics with a short horizon: 2 runs x (1 + 2 initial + 1 iteration) rollouts
PHYSICS = ExperimentConfig(runs=2, iterations=1, n_initial=3, motion_duration=0.4, settle=0.1)


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


def _run(out, config, **options):
    return reproduce(config, out, ReproduceOptions(video=None, progress=False, **options))


def _checkpoints(out: pathlib.Path) -> dict:
    folder = out / CHECKPOINT_DIR
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*_run*.json"))}


@pytest.mark.parametrize("config", [KINEMATIC, PHYSICS], ids=["kinematic", "physics"])
def test_ray_gives_the_numbers_of_the_process_pool_and_of_one_worker(local_ray, tmp_path, config):
    reports = {
        "one": _run(tmp_path / "one", config, workers=1),
        "pool": _run(tmp_path / "pool", config, workers=2),
        "ray": _run(tmp_path / "ray", config, backend="ray"),
        "runs": _run(tmp_path / "runs", config, backend="ray", ray_tasks="runs"),
    }
    assert numbers(reports["runs"]) == numbers(reports["one"])
    assert numbers(reports["ray"]) == numbers(reports["one"])
    assert numbers(reports["pool"]) == numbers(reports["one"])
    checkpoints = {name: _checkpoints(tmp_path / name) for name in reports}
    assert len(checkpoints["one"]) == config.runs * len(config.methods)
    for name in ("pool", "ray", "runs"):
        assert checkpoints[name] == checkpoints["one"], name
    for name, tasks in [("ray", "rollouts"), ("runs", "runs")]:
        timing = reports[name]["timing"][config.methods[0]]
        assert timing["backend"] == "ray" and timing["workers"] == 2  # the cluster's CPUs
        assert timing["ray_tasks"] == tasks


def test_run_tasks_resume_keeps_finished_runs_and_continues_the_others(local_ray, tmp_path):
    """Run 0 finished at 6 iterations, run 1 checkpointed at 3: only run 1 is submitted again,
    from its checkpoint, and the result is the uninterrupted experiment's, bit for bit."""
    longer = dataclasses.replace(KINEMATIC, iterations=6)
    fresh = _run(tmp_path / "fresh", longer, workers=2)
    _run(tmp_path / "mixed", KINEMATIC, backend="ray", ray_tasks="runs")
    for method in longer.methods:
        name = f"{method}_run000.json"
        shutil.copy(tmp_path / "fresh" / CHECKPOINT_DIR / name, tmp_path / "mixed" / CHECKPOINT_DIR)
    resumed = _run(tmp_path / "mixed", longer, resume=True, backend="ray", ray_tasks="runs")
    assert numbers(resumed) == numbers(fresh)
    assert _checkpoints(tmp_path / "mixed") == _checkpoints(tmp_path / "fresh")
    for method in longer.methods:  # run 1's three new rollouts only: run 0 was not run again
        assert resumed["timing"][method]["rollouts"] == 3


def test_run_tasks_need_the_ray_backend(tmp_path):
    process = _cli("--out", str(tmp_path / "run"), "--ray-tasks", "runs")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and len(stderr.strip().splitlines()) == 1, stderr
    assert "--ray-tasks runs schedules Ray tasks: add --backend ray" in stderr
    assert not (tmp_path / "run").exists()


def _cli(*args: str, **popen) -> subprocess.Popen:
    command = [sys.executable, "-m", "stiffflop_sim.cli", "reproduce", *args, "--quiet"]
    return subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen
    )


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_unreachable_address_is_one_line_and_the_command_can_be_rerun(tmp_path):
    out = tmp_path / "run"
    address = f"127.0.0.1:{_free_port()}"  # nothing listens there
    for _ in range(2):  # the second time too: the refusal left nothing in --out
        started = time.monotonic()
        process = _cli("--out", str(out), "--backend", "ray", "--address", address)
        _, stderr = process.communicate(timeout=120)
        assert time.monotonic() - started < 60  # not retried for minutes, as ray.init does
        lines = stderr.strip().splitlines()
        assert process.returncode == 2 and len(lines) == 1, stderr
        assert f"--address {address}: no Ray cluster answers there" in lines[0]
        assert "ray start --head" in lines[0]


def test_a_malformed_address_and_an_address_without_ray_are_refused(tmp_path):
    for args, expected in [
        (["--backend", "ray", "--address", "headnode"], "allowed: HOST:PORT"),
        (["--address", "127.0.0.1:6379"], "add --backend ray"),
    ]:
        process = _cli("--out", str(tmp_path / "run"), *args)
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == 2 and len(stderr.strip().splitlines()) == 1, stderr
        assert expected in stderr, stderr


def test_without_ray_installed_the_error_says_how_to_install_it(tmp_path):
    code = (
        "import sys; sys.modules['ray'] = None\n"  # makes `import ray` fail, as if not installed
        "from stiffflop_sim.cli import main\n"
        f"sys.exit(main(['reproduce', '--out', {str(tmp_path / 'run')!r}, '--backend', 'ray']))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert "needs the ray package" in lines[0] and "pip install" in lines[0]


LONG = ExperimentConfig(runs=2, iterations=200, evaluator="kinematic")
# three in a row, to show it holds (one in a full suite under load had aborted Ray's core
# worker: exit 1, its C++ check on stderr); the middle one a SIGTERM
SIGNALS = [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGINT, 130)]


@pytest.mark.parametrize("tasks", ["rollouts", "runs"])
def test_signals_under_ray_stop_on_one_line_every_time_and_resume_gives_the_same_numbers(
    local_ray, tmp_path, tasks
):
    options = ["--evaluator", "kinematic", "--runs", "2", "--iterations", "200", "--no-video"]
    for attempt, (sig, code) in enumerate(SIGNALS):
        out = tmp_path / f"run{attempt}"
        process = _cli(
            "--out", str(out), *options, "--backend", "ray", "--address", local_ray,
            "--ray-tasks", tasks,
            start_new_session=True,  # its own process group, as a terminal's foreground job
        )  # fmt: skip
        deadline = time.monotonic() + 120
        while len(list((out / CHECKPOINT_DIR).glob("*_run*.json"))) < 2:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "no checkpoint within 120 s"
            time.sleep(0.1)
        # both initial batches are on disk: 360 rollouts to go, seconds of work
        assert process.poll() is None, "the run ended before it could be interrupted"
        sent = time.monotonic()
        os.killpg(process.pid, sig)
        _, stderr = process.communicate(timeout=60)
        elapsed = time.monotonic() - sent
        assert process.returncode == code, (attempt, stderr)
        lines = stderr.strip().splitlines()  # one line: no trace of Ray's
        assert len(lines) == 1 and lines[0].endswith("continue with --resume"), (attempt, stderr)
        assert f"interrupted ({signal.Signals(sig).name}) after" in lines[0]
        assert elapsed < 1.0, f"attempt {attempt}: {elapsed:.2f} s to exit"  # measured 0.2-0.5 s
    resumed = _run(out, LONG, resume=True, backend="ray", ray_tasks=tasks)
    fresh = _run(tmp_path / "fresh", LONG, workers=2)
    assert numbers(resumed) == numbers(fresh)
    assert _checkpoints(out) == _checkpoints(tmp_path / "fresh")


# An interrupt while rollouts run, in a driver of its own (argv[1]: the cluster's address):
# ray.cancel is counted (and not done); prints what was raised, where, and what is left.
INTERRUPTED_DRIVER = """
import json, os, signal, sys, threading, traceback
import numpy as np
import ray
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import make_evaluator
from stiffflop_learning.experiment.rollouts.ray_backend import RayPool, RaySession

cancels = []
ray.cancel = lambda *args, **kwargs: cancels.append(args)
config = ExperimentConfig()  # physics: ~0.2 s a rollout, 200 of them on 2 CPUs
demo = task.demonstration(config)
session = RaySession(sys.argv[1], None)
pool = RayPool(demo.decoder, make_evaluator(config, demo.goal), session)
rng = np.random.default_rng(0)
for i in range(200):
    pool.submit(i, demo.policy + 0.01 * demo.natural_scale * rng.standard_normal(36))

class Stop(KeyboardInterrupt):
    pass

def stop(signum, frame):  # as the runner's handler does
    raise Stop

signal.signal(signal.SIGINT, stop)
pool.next_done()  # the workers are set up and at work
threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
try:
    while pool.pending:
        pool.next_done()
    outcome = {"raised": None}
except KeyboardInterrupt as interrupt:
    files = [frame.f_code.co_filename for frame, _ in traceback.walk_tb(interrupt.__traceback__)]
    outcome = {
        "raised": type(interrupt).__name__,
        "ray_frames": [f for f in files if f"{os.sep}ray{os.sep}" in f],
        "cancels": len(cancels),
        "connected": ray.is_initialized(),
    }
print(json.dumps(outcome))
"""


def test_an_interrupt_is_raised_outside_ray_and_ends_the_tasks_without_ray_cancel(local_ray):
    """The cause of the abort: the handler's exception raised inside ``ray.wait`` (Ray's C++
    core checks for signals and raises a plain KeyboardInterrupt there), then a
    ``ray.cancel`` of every task, which races the completion of those finishing (Ray 2.61:
    ``Check failed: it != submissible_tasks_.end() Tried to complete task that was not
    pending``).  Now the handler runs after the Ray call, its own exception intact, and the
    driver, which joined the cluster, shuts its connection down (its job ends; Ray stops the
    job's tasks) instead of cancelling them."""
    result = subprocess.run(
        [sys.executable, "-c", INTERRUPTED_DRIVER, local_ray],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    outcome = json.loads(result.stdout.strip().splitlines()[-1])
    assert outcome["raised"] == "Stop", outcome  # the handler's own, not Ray's stand-in
    assert outcome["ray_frames"] == [], outcome  # raised out of every Ray call
    assert outcome["cancels"] == 0, outcome
    assert outcome["connected"] is False, outcome  # shut down: the tasks end with the job


def _descendants(command: str) -> list[int]:
    """PIDs of this process's descendants whose command line starts with ``command`` (Linux
    /proc: Ray titles a worker by its task, ``ray::NAME``)."""
    parents = {}
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat, line = (entry / "stat").read_text(), (entry / "cmdline").read_bytes()
        except OSError:  # ended meanwhile
            continue
        parents[int(entry.name)] = (int(stat.rsplit(")", 1)[1].split()[1]), line)

    def descends(pid: int) -> bool:
        while pid in parents and pid > 1:
            pid = parents[pid][0]
            if pid == os.getpid():
                return True
        return False

    title = command.encode()
    return [p for p, (_, cmd) in parents.items() if cmd.startswith(title) and descends(p)]


@pytest.mark.skipif(not pathlib.Path("/proc/self/stat").is_file(), reason="needs Linux /proc")
def test_a_run_task_whose_worker_is_killed_is_run_again_to_the_same_numbers(local_ray, tmp_path):
    config = dataclasses.replace(LONG, iterations=400)
    out, killed = tmp_path / "killed", []

    def kill_a_run_task() -> None:  # as soon as both first snapshots are on disk
        deadline = time.monotonic() + 120
        while len(list((out / CHECKPOINT_DIR).glob("*_run*.json"))) < 2:
            if time.monotonic() > deadline:
                return
            time.sleep(0.02)
        for pid in _descendants("ray::_whole_run")[:1]:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    killer = threading.Thread(target=kill_a_run_task, daemon=True)
    killer.start()
    report = _run(out, config, backend="ray", ray_tasks="runs")
    killer.join()
    assert killed, "no run task was running when both first checkpoints were on disk"
    fresh = _run(tmp_path / "fresh", config, workers=2)
    assert numbers(report) == numbers(fresh)
    assert _checkpoints(out) == _checkpoints(tmp_path / "fresh")
