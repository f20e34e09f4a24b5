"""stiffflop_sim.reproduce: determinism over workers, resume, outputs, failed rollouts, errors."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from stiffflop_sim import evaluate, reproduce, reproduce_outputs, simulate
from stiffflop_sim.reproduce import reproduce as run_reproduce

TIMING_KEYS = {"wall_time_s", "total_wall_time_s", "rollouts_per_second", "rollouts", "timing"}


def _numbers(report: dict) -> dict:
    """The report without timings, worker count and per-invocation rollout counts."""
    clean = {k: v for k, v in report.items() if k not in TIMING_KEYS}
    clean["options"] = {k: v for k, v in report["options"].items() if k != "workers"}
    return clean


def _kinematic(out, **kwargs) -> dict:
    options = dict(runs=2, iterations=4, evaluator="kinematic", video=False, progress=False)
    return run_reproduce(out, **{**options, **kwargs})


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    return _kinematic(tmp_path_factory.mktemp("full"), workers=1, method="both")


def test_reports_are_identical_for_one_and_two_workers(uninterrupted, tmp_path):
    two = _kinematic(tmp_path, workers=2, method="both")
    assert _numbers(two) == _numbers(uninterrupted)


def test_report_holds_every_iteration_of_every_run(uninterrupted):
    for name in ("rwr", "cma"):
        runs = uninterrupted["methods"][name]["runs"]
        assert len(runs) == 2
        for run in runs:
            assert [it["iteration"] for it in run["iterations"]] == [0, 1, 2, 3, 4]
            assert [it["rollouts"] for it in run["iterations"]] == [20, 21, 22, 23, 24]
            rewards = [it["reward"] for it in run["iterations"]]
            assert rewards == sorted(rewards)  # best so far
            assert len(run["iterations"][-1]["distances_mm"]) == 3
        mean_curve = np.mean([[it["reward"] for it in r["iterations"]] for r in runs], axis=0)
        expected = int(np.argmax(mean_curve >= 0.9 * mean_curve[-1]))
        assert uninterrupted["methods"][name]["summary"]["mean_curve_convergence_iteration"] == (
            expected
        )


def test_resume_with_more_iterations_equals_an_uninterrupted_run(uninterrupted, tmp_path):
    _kinematic(tmp_path, iterations=2, workers=1, method="both")
    resumed = _kinematic(tmp_path, iterations=4, workers=1, method="both", resume=True)
    assert _numbers(resumed) == _numbers(uninterrupted)


def test_resume_after_a_crash_equals_an_uninterrupted_run(uninterrupted, tmp_path, monkeypatch):
    calls = {"n": 0}
    save = reproduce._save_checkpoint

    def crash_after_three(*args):
        save(*args)
        calls["n"] += 1
        if calls["n"] == 3:  # rwr run 1 after its initial batch, then run 0 and 1 ...
            raise KeyboardInterrupt("simulated interruption")

    monkeypatch.setattr(reproduce, "_save_checkpoint", crash_after_three)
    with pytest.raises(KeyboardInterrupt):
        _kinematic(tmp_path, workers=1, method="both")
    monkeypatch.setattr(reproduce, "_save_checkpoint", save)
    resumed = _kinematic(tmp_path, workers=1, method="both", resume=True)
    assert _numbers(resumed) == _numbers(uninterrupted)


def test_both_methods_write_the_sample_efficiency_figure(tmp_path):
    _kinematic(tmp_path, runs=1, iterations=0, workers=1, method="both")
    assert (tmp_path / "sample_efficiency.png").stat().st_size > 0


def test_physics_run_writes_every_output_with_finite_numbers(tmp_path, monkeypatch):
    monkeypatch.setattr(reproduce_outputs, "VIDEO_SIZE", (160, 120))
    monkeypatch.setattr(reproduce_outputs, "VIDEO_FPS", 5)
    monkeypatch.setattr(reproduce, "N_INITIAL", 4)  # 6 physics rollouts instead of 22
    report = run_reproduce(tmp_path, runs=1, iterations=2, workers=2, progress=False)
    for name in ("report.json", "convergence.png", "tips.png", "reach.mp4", "policy.npz"):
        assert (tmp_path / name).stat().st_size > 0, name
    stored = json.loads((tmp_path / "report.json").read_text())  # allow_nan=False on write
    assert stored["evaluator"] == "physics"
    run = report["methods"]["rwr"]["runs"][0]
    values = [it["reward"] for it in run["iterations"]] + run["final"]["distances_mm"]
    values += report["imitation"]["distances_mm"]
    assert np.all(np.isfinite(values))
    t, cc = simulate.load_trajectory(tmp_path / "policy.npz", n_modules=2)
    assert cc.shape == (t.size, 2, 3) and t[-1] == pytest.approx(evaluate.T_MOTION)
    with np.load(tmp_path / "policy.npz") as blob:
        assert blob["policy"].shape == (36,) and blob["goal"].shape == (9,)
        achieved = blob["achieved_goal"]
    # `stiffflop simulate policy.npz --settle 0.3 --duration 2.01` replays it to the same tips
    from learning import pipeline
    from stiffflop_sim import model

    record = simulate.run_trajectory(
        model.load_model(), t, cc, settle=evaluate.SETTLE, duration=evaluate.T_MOTION + 0.01
    )
    times = evaluate.T_MOTION * np.asarray(pipeline.GOAL_TIMES)
    tips = np.stack([np.interp(times, record.time, record.tip[:, i]) for i in range(3)], -1)
    np.testing.assert_allclose(tips.ravel(), achieved, atol=1e-6)


def test_physics_evaluator_turns_divergence_into_a_failed_rollout():
    from learning import pipeline

    demo = pipeline.default_demonstration()
    too_coarse = evaluate.PhysicsEvaluator(demo.goal, timestep=0.02)  # model default: 1 ms
    rollout = evaluate.evaluate_policy(demo.policy, demo.decoder, too_coarse)
    assert not rollout.ok and rollout.reward == 0.0 and "unstable" in rollout.message
    assert np.all(np.isfinite(rollout.goal))  # the goal it aimed at, for the search


def test_the_tip_projection_makes_the_physics_imitation_follow_its_kinematics():
    """The imitation asks for 41 pressure-infeasible module targets (t <= 0.4 and 0.62-1).
    Projected per module they shift the tip by up to 11.5 mm and the physics tip at t = 0.2
    misses the octopus by 14.5 mm; projected jointly to keep the tip, it is within 1 mm of
    the CC kinematics' 5.8 mm (measured 5.0 mm)."""
    from learning import pipeline

    demo = pipeline.default_demonstration()
    kinematic = evaluate.evaluate_policy(
        demo.policy, demo.decoder, evaluate.KinematicEvaluator(demo.goal)
    )
    by_tip, by_module = (
        evaluate.evaluate_policy(
            demo.policy, demo.decoder, evaluate.PhysicsEvaluator(demo.goal, feasibility=mode)
        )
        for mode in ("tip", "module")
    )
    assert by_tip.ok and by_module.ok
    gap_tip = np.abs(by_tip.distances - kinematic.distances)
    gap_module = np.abs(by_module.distances - kinematic.distances)
    assert np.all(gap_tip < 1e-3)  # m, at every goal time
    assert gap_module[0] > 5e-3
    assert by_tip.reward > by_module.reward


def test_unstable_rollouts_get_reward_zero_and_the_search_continues(tmp_path, monkeypatch):
    calls = {"n": 0}

    def flaky_run(self, cc, t):
        calls["n"] += 1
        if calls["n"] % 4 == 0:
            raise simulate.SimulationUnstableError("injected divergence", None, 0)
        tip = evaluate.kinematics.tip_pose(cc)[0]  # a cheap stand-in for the physics
        return argparse.Namespace(time=evaluate.T_MOTION * np.asarray(t), tip=tip, summary={})

    monkeypatch.setattr(evaluate.PhysicsEvaluator, "run", flaky_run)
    report = run_reproduce(tmp_path, runs=1, iterations=6, workers=1, video=False, progress=False)
    run = report["methods"]["rwr"]["runs"][0]
    assert run["n_failed_rollouts"] >= 5
    assert all("injected divergence" in f["message"] for f in run["failures"])
    failed = [f["rollout"] for f in run["failures"]]
    assert all(run["reward_per_rollout"][i] == 0.0 for i in failed)
    assert len(run["iterations"]) == 7 and run["final"]["reward"] > 0


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"runs": 0}, "runs=0"),
        ({"iterations": -1}, "iterations=-1"),
        ({"workers": 0}, "workers=0"),
        ({"method": "pso"}, "method='pso'"),
        ({"evaluator": "fem"}, "evaluator='fem'"),
    ],
)
def test_bad_options_raise_a_value_error_naming_them(tmp_path, options, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        run_reproduce(tmp_path, **options)


def test_non_empty_folder_without_resume_is_refused(tmp_path):
    (tmp_path / "old.txt").write_text("x")
    with pytest.raises(ValueError, match="not empty"):
        run_reproduce(tmp_path, evaluator="kinematic")


def test_unwritable_folder_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="not writable|not a folder"):
        run_reproduce(blocker / "out", evaluator="kinematic")


@pytest.mark.parametrize(("option", "value"), [("runs", 3), ("seed", 1), ("method", "cma")])
def test_resume_with_other_options_is_refused(tmp_path, option, value):
    _kinematic(tmp_path, runs=1, iterations=0, workers=1)
    with pytest.raises(ValueError, match=f"resume: {option}="):
        _kinematic(
            tmp_path, **{"runs": 1, "iterations": 0, "workers": 1, option: value}, resume=True
        )


def test_resume_with_fewer_iterations_than_done_is_refused(tmp_path):
    _kinematic(tmp_path, runs=1, iterations=2, workers=1)
    with pytest.raises(ValueError, match="iterations=1 is fewer"):
        _kinematic(tmp_path, runs=1, iterations=1, workers=1, resume=True)


def test_cli_reports_user_errors_on_one_line(tmp_path, capsys):
    from stiffflop_sim import cli

    code = cli.main(["reproduce", "--out", str(tmp_path), "--runs", "0"])
    assert code != 0
    err = capsys.readouterr().err
    assert "runs=0" in err and err.count("\n") == 1
