"""RolloutPool and the experiment under signals: dead workers, Ctrl-C, SIGTERM, resume."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
import traceback

import numpy as np
import pytest

from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.outputs.report import numbers
from stiffflop_learning.experiment.rollouts.evaluators import (
    KinematicEvaluator,
    evaluate_policy,
    make_evaluator,
)
from stiffflop_learning.experiment.rollouts.pool import RolloutPool, WorkersKeepDying
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce

ROOT = pathlib.Path(__file__).resolve().parents[2]


class _DiesOnce(KinematicEvaluator):
    """Kinematic rollouts; the first evaluation anywhere kills its worker with SIGKILL, as the
    kernel's out-of-memory killer would (a marker file makes it happen once)."""

    def __init__(self, goal, config, marker: pathlib.Path, always: bool = False):
        super().__init__(goal, config)
        self.marker, self.always = marker, always

    def evaluate(self, cc, t):
        if self.always or not self.marker.exists():
            self.marker.write_text("killed")
            os.kill(os.getpid(), signal.SIGKILL)
        return super().evaluate(cc, t)


def _policies(n: int) -> list[np.ndarray]:
    demo = task.demonstration()
    rng = np.random.default_rng(3)
    return [demo.policy + 0.03 * demo.natural_scale * rng.standard_normal(36) for _ in range(n)]


def test_a_killed_worker_is_replaced_and_its_rollouts_rerun(tmp_path):
    demo, policies = task.demonstration(), _policies(8)
    plain = KinematicEvaluator(demo.goal, ExperimentConfig())
    # one at a time, as the dying evaluator (a subclass) is evaluated: a pool's kinematic
    # batches are the stack's, equal to these to round-off only
    expected = [evaluate_policy(policy, demo.decoder, plain) for policy in policies]
    dying = _DiesOnce(demo.goal, ExperimentConfig(), tmp_path / "marker")
    with RolloutPool(demo.decoder, dying, workers=2) as pool:
        got = pool.map(policies)
        assert pool.restarts == 1 and (tmp_path / "marker").exists()
    assert [r.reward for r in got] == [r.reward for r in expected]
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a.goal, b.goal)


def test_workers_that_keep_dying_end_the_run_with_a_clear_error(tmp_path):
    demo = task.demonstration()
    dying = _DiesOnce(demo.goal, ExperimentConfig(), tmp_path / "marker", always=True)
    with RolloutPool(demo.decoder, dying, workers=2) as pool:
        with pytest.raises(WorkersKeepDying, match="--resume"):
            pool.map(_policies(2))


LONG = ["--evaluator", "kinematic", "--runs", "2", "--iterations", "400", "--workers", "2"]


def _start(out: pathlib.Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "stiffflop_sim.cli", "reproduce", "--out", str(out), *LONG]
    return subprocess.Popen(
        [*command, "--no-video", "--quiet"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )


def _wait_for_checkpoints(out: pathlib.Path, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + 120
    while len(list((out / "checkpoints").glob("*.json"))) < 2:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no checkpoint within 120 s"
        time.sleep(0.1)
    time.sleep(1.0)  # well into the iterations


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_to_the_process_group_stops_the_run_on_one_line(tmp_path, sig, code):
    out = tmp_path / "run"
    process = _start(out)
    _wait_for_checkpoints(out, process)
    sent = time.monotonic()
    os.killpg(process.pid, sig)
    stdout, stderr = process.communicate(timeout=30)
    assert time.monotonic() - sent < 1.0  # measured: 0.04-0.07 s
    assert process.returncode == code, stderr
    assert "Traceback" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith("continue with --resume"), stderr
    assert f"interrupted ({signal.Signals(sig).name}) after" in lines[0]


def test_resume_after_ctrl_c_gives_the_numbers_of_an_uninterrupted_run(tmp_path):
    out = tmp_path / "run"
    process = _start(out)
    _wait_for_checkpoints(out, process)
    os.killpg(process.pid, signal.SIGINT)
    process.communicate(timeout=30)
    assert process.returncode == 130
    config = ExperimentConfig(evaluator="kinematic", runs=2, iterations=400)
    options = ReproduceOptions(workers=1, video=None, progress=False)
    resumed = reproduce(config, out, dataclasses.replace(options, resume=True))
    fresh = reproduce(config, tmp_path / "fresh", options)
    for name in ("methods", "imitation", "best"):
        assert resumed[name] == fresh[name]


def test_a_signal_while_the_pool_waits_is_raised_out_of_the_executor_and_kills_the_workers():
    """The handler (here raising ``Stop``, as the runner's raises) runs after the executor's
    wait, not inside it (``concurrent.futures``, ``threading``): the wait returns every
    ``POLL_S`` and lets the signal through; the pool then kills its workers."""

    class Stop(KeyboardInterrupt):
        pass

    def stop(signum, frame):
        raise Stop

    demo = task.demonstration()
    physics = make_evaluator(ExperimentConfig(), demo.goal)  # ~0.2 s a rollout: the pool waits
    previous = signal.signal(signal.SIGINT, stop)
    try:
        with RolloutPool(demo.decoder, physics, workers=2, keep_records=False) as pool:
            for index, policy in enumerate(_policies(40)):
                pool.submit(index, policy)
            pool.next_done()  # the workers are set up and at work
            workers = pool.worker_pids()
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
            with pytest.raises(Stop) as raised:
                while pool.pending:
                    pool.next_done()
    finally:
        signal.signal(signal.SIGINT, previous)
    files = [frame.f_code.co_filename for frame, _ in traceback.walk_tb(raised.tb)]
    inside = [f for f in files if f"concurrent{os.sep}futures" in f or f.endswith("threading.py")]
    assert inside == [], files
    assert len(workers) == 2
    for pid in workers:  # killed and reaped
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


class _StopsAfter(RolloutPool):
    """A pool that raises KeyboardInterrupt, as the runner's signal handler does, once
    ``limit`` rollouts have come back."""

    limit = 0

    def next_done(self):
        if self.limit <= 0:
            raise KeyboardInterrupt
        type(self).limit -= 1
        return super().next_done()


@pytest.mark.parametrize("limit", [25, 45, 52])  # in run 1's initial batch, in the iterations
def test_an_interrupt_between_checkpoint_writes_resumes_to_the_same_numbers(
    tmp_path, monkeypatch, limit
):
    from stiffflop_learning.experiment import runner
    from stiffflop_learning.experiment.search import schedule

    # 20 initial policies: the limits above fall in run 1's initial batch and in the iterations
    config = ExperimentConfig(evaluator="kinematic", runs=2, iterations=12, n_initial=20)
    options = ReproduceOptions(workers=1, video=None, progress=False)
    fresh = reproduce(config, tmp_path / "fresh", options)
    monkeypatch.setattr(schedule, "CHECKPOINT_EVERY_S", 3600.0)  # only the last flush writes
    monkeypatch.setattr(_StopsAfter, "limit", limit)
    monkeypatch.setattr(
        runner,
        "RolloutPool",
        lambda decoder, evaluator, workers, **kw: _StopsAfter(decoder, evaluator, workers, **kw),
    )
    with pytest.raises(KeyboardInterrupt):
        reproduce(config, tmp_path / "run", options)
    monkeypatch.undo()
    on_disk = [
        len(json.loads(p.read_text())["history"]["rewards"])
        for p in sorted((tmp_path / "run" / "checkpoints").glob("rwr_run*.json"))
    ]
    assert 0 < sum(on_disk) < 2 * config.budget  # the run stopped midway, its state written
    resumed = reproduce(config, tmp_path / "run", dataclasses.replace(options, resume=True))
    assert numbers(resumed) == numbers(fresh)
