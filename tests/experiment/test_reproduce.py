"""stiffflop_learning.experiment.reproduce: determinism over workers, resume, outputs, failures,
errors."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from stiffflop_learning import pipeline
from stiffflop_learning.experiment import runner as reproduce_module
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.outputs.report import numbers, summary_text
from stiffflop_learning.experiment.rollouts.evaluators import (
    KinematicEvaluator,
    PhysicsEvaluator,
    evaluate_policy,
    failed,
)
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_learning.experiment.search.history import checkpoint_path
from stiffflop_learning.experiment.search.search import make_search
from stiffflop_learning.rwr import RWRSearch
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.run import trajectory as trajectory_module
from stiffflop_sim.video.options import VideoOptions

# the paper's 20 initial policies: the counts below are written for them
KINEMATIC = ExperimentConfig(
    runs=2, iterations=4, n_initial=20, evaluator="kinematic", method="both"
)


def run(out, config=KINEMATIC, **options) -> dict:
    """``reproduce`` on one worker, no video, no progress bars (``options``: over these)."""
    plain = {"workers": 1, "video": None, "progress": False}
    return reproduce(config, out, ReproduceOptions(**{**plain, **options}))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    return run(tmp_path_factory.mktemp("full"))


def test_reports_are_identical_for_one_and_two_workers(uninterrupted, tmp_path):
    assert numbers(run(tmp_path, workers=2)) == numbers(uninterrupted)


def test_report_holds_every_iteration_of_every_run(uninterrupted):
    for name in ("rwr", "cma"):
        runs = uninterrupted["methods"][name]["runs"]
        assert len(runs) == 2
        for one in runs:
            assert [it["iteration"] for it in one["iterations"]] == [0, 1, 2, 3, 4]
            assert [it["rollouts"] for it in one["iterations"]] == [20, 21, 22, 23, 24]
            rewards = [it["reward"] for it in one["iterations"]]
            assert rewards == sorted(rewards)  # best so far
            assert len(one["iterations"][-1]["distances_mm"]) == 3
        mean_curve = np.mean([[it["reward"] for it in r["iterations"]] for r in runs], axis=0)
        expected = int(np.argmax(mean_curve >= 0.9 * mean_curve[-1]))
        summary = uninterrupted["methods"][name]["summary"]
        assert summary["mean_curve_convergence_iteration"] == expected


def test_rollout_zero_of_every_run_is_the_imitation(uninterrupted):
    for name in ("rwr", "cma"):
        for one in uninterrupted["methods"][name]["runs"]:
            assert one["reward_per_rollout"][0] == uninterrupted["imitation"]["reward"]


def test_resume_with_more_iterations_equals_an_uninterrupted_run(uninterrupted, tmp_path):
    run(tmp_path, KINEMATIC.replace(iterations=2))
    resumed = run(tmp_path, resume=True)
    assert numbers(resumed) == numbers(uninterrupted)


def test_the_config_is_written_and_checkpoints_are_versioned_json(uninterrupted, tmp_path):
    run(tmp_path, KINEMATIC.replace(runs=1, iterations=0, method="cma"))
    stored = json.loads((tmp_path / "config.json").read_text())
    assert ExperimentConfig.from_json(stored) == KINEMATIC.replace(
        runs=1, iterations=0, method="cma"
    )
    blob = json.loads(checkpoint_path(tmp_path, "cma", 0).read_text())
    assert blob["format"] == "stiffflop-experiment-checkpoint" and blob["version"] == 1


def test_the_trust_region_reaches_the_search_and_an_older_config_reads_without_it():
    demo = task.demonstration(KINEMATIC)
    seed = np.random.SeedSequence(0)
    assert make_search("rwr", demo, KINEMATIC, seed).search.max_step == 4.0
    off = KINEMATIC.replace(rwr_max_step=None)
    assert make_search("rwr", demo, off, seed).search.max_step is None
    blob = KINEMATIC.to_json()
    del blob["rwr_max_step"]  # a config.json written before the setting: no trust region then
    assert ExperimentConfig.from_json(blob) == off


def test_the_goal_ridge_and_the_cap_per_direction_reach_the_search_and_older_files_lack_them():
    demo = task.demonstration(KINEMATIC)
    search = make_search("rwr", demo, KINEMATIC, np.random.SeedSequence(0)).search
    np.testing.assert_array_equal(search.sigma0_goal, np.diag(np.full(9, 1e-5**2)))
    assert search.direction_step == KINEMATIC.rwr_direction_step == 2.0
    blob = KINEMATIC.to_json()
    del blob["rwr_goal_ridge"], blob["rwr_direction_step"]  # written before the settings
    older = KINEMATIC.replace(rwr_goal_ridge=0.0, rwr_direction_step=None)
    assert ExperimentConfig.from_json(blob) == older
    state = search.state_dict()
    del state["direction_step"]  # a checkpoint written before the setting: no cap then
    assert RWRSearch.from_state_dict(state).direction_step is None


def test_a_folder_written_before_the_trust_region_resumes_as_it_ran(tmp_path):
    plain = KINEMATIC.replace(runs=1, method="rwr", rwr_max_step=None)
    run(tmp_path / "old", plain.replace(iterations=2))
    path = tmp_path / "old" / "config.json"
    blob = json.loads(path.read_text())
    del blob["rwr_max_step"]  # as the version before the setting wrote it
    path.write_text(json.dumps(blob))
    # the command line's config: the new default, which the folder did not run with
    resumed = run(tmp_path / "old", plain.replace(rwr_max_step=4.0, iterations=4), resume=True)
    assert numbers(resumed) == numbers(run(tmp_path / "new", plain.replace(iterations=4)))
    with pytest.raises(UserInputError, match="rwr_max_step=3.0 differs"):  # a choice: refused
        run(tmp_path / "old", plain.replace(rwr_max_step=3.0, iterations=4), resume=True)


def test_a_folder_written_before_the_goal_ridge_and_the_cap_resumes_as_it_ran(tmp_path):
    older = KINEMATIC.replace(runs=1, method="rwr", rwr_goal_ridge=0.0, rwr_direction_step=None)
    run(tmp_path / "old", older.replace(iterations=2))
    config_file = tmp_path / "old" / "config.json"
    blob = json.loads(config_file.read_text())
    del blob["rwr_goal_ridge"], blob["rwr_direction_step"]  # as the version before wrote it
    config_file.write_text(json.dumps(blob))
    checkpoint = checkpoint_path(tmp_path / "old", "rwr", 0)
    payload = json.loads(checkpoint.read_text())
    del payload["search"]["search"]["direction_step"]  # nor did its checkpoints hold it
    checkpoint.write_text(json.dumps(payload))
    # the command line's config: today's defaults, which the folder did not run with
    resumed = run(
        tmp_path / "old", KINEMATIC.replace(runs=1, method="rwr", iterations=4), resume=True
    )
    assert numbers(resumed) == numbers(run(tmp_path / "new", older.replace(iterations=4)))


def test_a_checkpoint_of_another_version_is_refused(tmp_path):
    config = KINEMATIC.replace(runs=1, iterations=0, method="rwr")
    run(tmp_path, config)
    path = checkpoint_path(tmp_path, "rwr", 0)
    blob = json.loads(path.read_text())
    path.write_text(json.dumps({**blob, "version": 99}))
    with pytest.raises(UserInputError, match="format version 99"):  # continuing reads it
        run(tmp_path, config.replace(iterations=1), resume=True)


def test_a_tampered_cma_checkpoint_is_refused(tmp_path):
    config = KINEMATIC.replace(runs=1, iterations=2, method="cma")
    run(tmp_path, config)
    path = checkpoint_path(tmp_path, "cma", 0)
    blob = json.loads(path.read_text())
    blob["history"]["policies"][3][0] += 1e-3  # not what replaying the strategy proposes
    path.write_text(json.dumps(blob))
    with pytest.raises(UserInputError, match="does not propose the policies on record"):
        run(tmp_path, config.replace(iterations=3), resume=True)  # continuing reads it


def test_both_methods_write_the_sample_efficiency_figure(tmp_path):
    run(tmp_path, KINEMATIC.replace(runs=1, iterations=0))
    assert (tmp_path / "sample_efficiency.png").stat().st_size > 0


def test_physics_run_writes_every_output_and_policy_npz_replays_with_no_flags(tmp_path):
    from stiffflop_sim import cli

    config = ExperimentConfig(runs=1, iterations=2, n_initial=4)  # 6 physics rollouts
    small = VideoOptions(fps=5, width=160, height=120)
    report = run(tmp_path / "exp", config, workers=2, video=small)
    out = tmp_path / "exp"
    for name in ("report.json", "convergence.png", "tips.png", "reach.mp4", "policy.npz"):
        assert (out / name).stat().st_size > 0, name
    stored = json.loads((out / "report.json").read_text())  # allow_nan=False on write
    assert stored["evaluator"] == "physics"
    one = report["methods"]["rwr"]["runs"][0]
    values = [it["reward"] for it in one["iterations"]] + one["final"]["distances_mm"]
    values += report["imitation"]["distances_mm"]
    assert np.all(np.isfinite(values))
    trajectory = trajectory_module.read_trajectory(out / "policy.npz", n_modules=2)
    assert trajectory.settle == config.settle
    assert trajectory.duration == config.motion_duration + config.tail
    with np.load(out / "policy.npz") as blob:
        assert blob["policy"].shape == (36,) and blob["goal"].shape == (9,)
        achieved, goal = blob["achieved_goal"], blob["goal"]
    # the video renders the search's own rollout of the best policy: its record, saved
    with np.load(out / "reach_run" / "run.npz") as blob:
        video_tip = blob["tip"]
    # its summary names the goals it was shown with (stiffflop view reach_run draws them)
    goals = json.loads((out / "reach_run" / "summary.json").read_text())["goals"]
    np.testing.assert_array_equal(np.ravel(goals["tips_m"]), goal)
    assert len(goals["labels"]) == 3
    # `stiffflop simulate policy.npz --out DIR` replays it, with no timing flags
    assert cli.main(["simulate", str(out / "policy.npz"), "--out", str(tmp_path / "replay")]) == 0
    with np.load(tmp_path / "replay" / "run.npz") as blob:
        time, tip = blob["time"], blob["tip"]
    np.testing.assert_array_equal(tip, video_tip)
    times = config.motion_duration * np.asarray(pipeline.GOAL_TIMES)
    tips = np.stack([np.interp(times, time, tip[:, i]) for i in range(3)], -1)
    np.testing.assert_allclose(tips.ravel(), achieved, atol=1e-9)


def test_physics_evaluator_turns_divergence_into_a_failed_rollout():
    demo = task.demonstration()
    too_coarse = PhysicsEvaluator(demo.goal, ExperimentConfig(timestep=0.02))  # model: 1 ms
    rollout = evaluate_policy(demo.policy, demo.decoder, too_coarse)
    assert not rollout.ok and rollout.reward == 0.0 and "unstable" in rollout.message
    assert np.all(np.isfinite(rollout.goal))  # the goal it aimed at, for the search


def test_the_tip_projection_makes_the_physics_imitation_follow_its_kinematics():
    """The imitation asks for 41 pressure-infeasible module targets (t <= 0.4 and 0.62-1).
    Projected per module they shift the tip by up to 11.5 mm and the physics tip at t = 0.2
    misses the octopus by 14.5 mm; projected jointly to keep the tip, it is within 1 mm of
    the CC kinematics' 5.8 mm (measured 5.0 mm)."""
    demo = task.demonstration()
    kinematic = evaluate_policy(
        demo.policy, demo.decoder, KinematicEvaluator(demo.goal, ExperimentConfig())
    )
    by_tip, by_module = (
        evaluate_policy(
            demo.policy,
            demo.decoder,
            PhysicsEvaluator(demo.goal, ExperimentConfig(feasibility=mode)),
        )
        for mode in ("tip", "module")
    )
    assert by_tip.ok and by_module.ok
    gap_tip = np.abs(by_tip.distances - kinematic.distances)
    gap_module = np.abs(by_module.distances - kinematic.distances)
    assert np.all(gap_tip < 1e-3)  # m, at every goal time
    assert gap_module[0] > 5e-3
    assert by_tip.reward > by_module.reward


class _EveryFourthFails(KinematicEvaluator):
    """Kinematic rollouts of which every fourth is reported failed, as an unstable one is."""

    calls = 0

    def evaluate(self, cc, t):
        type(self).calls += 1
        if type(self).calls % 4 == 0:
            return failed("unstable: injected divergence", np.asarray(t).size)
        return super().evaluate(cc, t)


def test_failed_rollouts_get_reward_zero_and_the_search_continues(tmp_path, monkeypatch):
    monkeypatch.setattr(
        reproduce_module, "make_evaluator", lambda config, goal: _EveryFourthFails(goal, config)
    )
    report = run(tmp_path, KINEMATIC.replace(runs=1, iterations=6, method="rwr"))
    one = report["methods"]["rwr"]["runs"][0]
    assert one["n_failed_rollouts"] >= 5
    assert all("injected divergence" in f["message"] for f in one["failures"])
    assert all(one["reward_per_rollout"][f["rollout"]] == 0.0 for f in one["failures"])
    assert len(one["iterations"]) == 7 and one["final"]["reward"] > 0


class _Buggy(KinematicEvaluator):
    def evaluate(self, cc, t):
        raise ZeroDivisionError("a bug in an evaluator")


def test_an_internal_error_in_a_rollout_propagates(tmp_path, monkeypatch):
    monkeypatch.setattr(
        reproduce_module, "make_evaluator", lambda config, goal: _Buggy(goal, config)
    )
    with pytest.raises(ZeroDivisionError):
        run(tmp_path, KINEMATIC.replace(runs=1, iterations=0, method="rwr"))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"runs": 0}, "runs=0"),
        ({"iterations": -1}, "iterations=-1"),
        ({"method": "pso"}, "method='pso'"),
        ({"evaluator": "fem"}, "evaluator='fem'"),
        ({"settle": float("nan")}, "settle=nan"),
        ({"rwr_max_step": 0.0}, "rwr_max_step=0.0"),
        ({"rwr_max_step": float("inf")}, "rwr_max_step=inf"),
        ({"rwr_direction_step": -2.0}, "rwr_direction_step=-2.0"),
        ({"rwr_goal_ridge": -1e-5}, "rwr_goal_ridge=-1e-05 m"),
        ({"rwr_goal_ridge": float("nan")}, "rwr_goal_ridge=nan m"),
    ],
)
def test_bad_settings_raise_a_user_input_error_naming_them(options, message):
    with pytest.raises(UserInputError, match=message):
        ExperimentConfig(**options)


def test_bad_worker_count_is_refused(tmp_path):
    with pytest.raises(UserInputError, match="--workers 0"):
        run(tmp_path, workers=0)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"workers": True}, "--workers True; must be an integer >= 1"),
        ({"backend": "mpi"}, "--backend 'mpi'; allowed: process, ray"),
        ({"ray_tasks": "runs"}, "--ray-tasks runs schedules Ray tasks: add --backend ray"),
        ({"address": "auto"}, "--address auto is the address of a Ray cluster"),
        ({"resume": True, "force": True}, "--resume continues a folder and --force starts it"),
        ({"video": True}, "video=True; allowed: a VideoOptions, or None for no video"),
    ],
)
def test_bad_options_are_refused_when_made_before_anything_is_written(options, message):
    with pytest.raises(UserInputError, match=re.escape(message)):
        ReproduceOptions(**options)


def test_the_config_comes_first(tmp_path):
    with pytest.raises(TypeError, match="config must be an ExperimentConfig"):
        reproduce(tmp_path, KINEMATIC)


def test_non_empty_folder_without_resume_is_refused(tmp_path):
    (tmp_path / "old.txt").write_text("x")
    with pytest.raises(UserInputError, match="not empty.*--resume"):
        run(tmp_path)


def test_unwritable_folder_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(UserInputError, match="not writable|not a folder"):
        run(blocker / "out")


@pytest.mark.parametrize(("option", "value"), [("runs", 3), ("seed", 1), ("method", "cma")])
def test_resume_with_other_settings_is_refused(tmp_path, option, value):
    config = KINEMATIC.replace(runs=1, iterations=0, method="rwr")
    run(tmp_path, config)
    with pytest.raises(UserInputError, match=f"resume: {option}="):
        run(tmp_path, config.replace(**{option: value}), resume=True)


def test_resume_with_fewer_iterations_than_done_is_refused(tmp_path):
    config = KINEMATIC.replace(runs=1, iterations=2, method="rwr")
    run(tmp_path, config)
    with pytest.raises(UserInputError, match="--iterations 1 is fewer"):
        run(tmp_path, config.replace(iterations=1), resume=True)


def test_cli_reports_user_errors_on_one_line(tmp_path, capsys):
    from stiffflop_sim import cli

    code = cli.main(["reproduce", "--out", str(tmp_path), "--runs", "0"])
    assert code == 2
    err = capsys.readouterr().err
    assert "runs=0" in err and err.count("\n") == 1


def test_report_totals_count_every_invocation(tmp_path):
    config = KINEMATIC.replace(runs=1, iterations=2, method="rwr")
    first = run(tmp_path, config)
    # 22 rollouts on record, as the progress bar and the timing count them; the imitation
    # stands for rollout 0, simulated once before the search
    assert first["rollouts"] == 22 and first["simulated_rollouts"] == 22
    assert first["timing"]["rwr"]["rollouts"] == 22
    longer = run(tmp_path, config.replace(iterations=5), resume=True)
    # 3 more, and the imitation simulated again by the second invocation
    assert longer["rollouts"] == 25 and longer["simulated_rollouts"] == 26
    assert longer["wall_time_s"] > first["wall_time_s"]


def test_rollouts_on_record_and_simulated_with_several_runs(tmp_path):
    report = run(tmp_path, KINEMATIC.replace(runs=3, iterations=1, method="rwr"))
    assert report["rollouts"] == 3 * 21  # what the bar counts
    assert report["simulated_rollouts"] == 3 * 20 + 1  # the imitation once for all runs
    line = summary_text(report).splitlines()[-1]
    assert line.startswith("63 rollouts on record (21 per run), 61 simulated in ")


def test_resuming_a_finished_folder_runs_and_rewrites_nothing(tmp_path):
    config = KINEMATIC.replace(runs=1, iterations=1, method="rwr")
    first = run(tmp_path, config)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    again = run(tmp_path, config, resume=True)
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before  # not one file written again, timing.json included
    assert again["finished_before"] and again["wall_time_s"] == first["wall_time_s"]


def test_force_starts_a_folder_afresh(tmp_path):
    config = KINEMATIC.replace(runs=1, iterations=1, method="rwr")
    run(tmp_path, config)
    with pytest.raises(UserInputError, match="--force to start afresh"):
        run(tmp_path, config.replace(seed=3))
    report = run(tmp_path, config.replace(seed=3), force=True)
    assert report["seed"] == 3 and report["rollouts"] == 21
