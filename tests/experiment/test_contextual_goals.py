"""``stiffflop contextual-goals`` on the kinematic evaluator (the paper's model) at a small
budget: held-out goals beat the imitation at 0 rollouts, an interrupted run resumes to the same
numbers, and ``stiffflop new-goals`` starts from the contextual policy."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from stiffflop_learning.contextual import ContextualSettings
from stiffflop_learning.experiment import ExperimentConfig
from stiffflop_learning.experiment.studies import contextual_goals
from stiffflop_learning.experiment.studies.contextual_goals import ContextualStudy, measure
from stiffflop_learning.experiment.studies.new_goals import (
    NewGoalsSettings,
    measure_new_goals,
    write_goals,
)
from stiffflop_learning.experiment.task import demonstration
from stiffflop_learning.pipeline import goal_distances
from stiffflop_sim import cli
from stiffflop_sim.errors import UserInputError

KINEMATIC = ExperimentConfig(evaluator="kinematic")
STUDY = ContextualStudy(budget=600, every=300, test_goals=8, fresh=True, reachable=False)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("contextual")
    return out, measure(KINEMATIC, out, STUDY)


def test_held_out_goals_beat_the_imitation_at_no_new_rollout(study):
    _, report = study
    test = np.array(report["test_goals_m"])
    demo = demonstration(KINEMATIC)
    imitation_mm = 1e3 * np.mean([goal_distances(demo.goal, g).mean() for g in test])
    curve = {p["rollouts"]: p["mean_mm"] for p in report["curve"]}
    assert sorted(curve) == [30, 300, 600]
    # measured, imitation 15.4 mm; the contextual policy at 30, 300, 600 rollouts: seed 0 (this
    # one) 14.19, 8.29, 2.67 mm; seed 1 14.68, 7.58, 3.84; seed 2 14.58, 8.11, 4.61
    assert curve[600] < 0.5 * imitation_mm
    assert curve[600] < curve[30]
    summary = report["summary"]
    assert summary["training_rollouts"] == 600 and summary["fresh_rollouts_per_goal"] == 75
    assert len(report["fresh"]) == 8 and all(r["rollouts"] == 75 for r in report["fresh"])


def test_an_interrupted_study_resumes_to_the_same_numbers(study, tmp_path):
    out, report = study
    part = ContextualStudy(**{**STUDY.__dict__, "budget": 300, "fresh": False})
    measure(KINEMATIC, tmp_path, part)  # stops at 300, as an interrupt after 300 would
    (tmp_path / "study.json").write_text((out / "study.json").read_text())  # the full study's
    resumed = measure(KINEMATIC, tmp_path, STUDY, resume=True)
    assert resumed["curve"] == report["curve"]
    assert resumed["fresh"] == report["fresh"]


def test_a_folder_written_before_exploration_was_a_setting_resumes_as_it_ran(study, tmp_path):
    """A folder of 2026-12-23 or before: no ``exploration`` in study.json or in the state."""
    out, report = study
    part = ContextualStudy(**{**STUDY.__dict__, "budget": 300, "fresh": False})
    measure(KINEMATIC, tmp_path, part)
    recorded = json.loads((out / "study.json").read_text())  # the full study's
    del recorded["study"]["settings"]["exploration"]
    (tmp_path / "study.json").write_text(json.dumps(recorded))
    state = json.loads((tmp_path / "contextual.json").read_text())
    del state["search"]["exploration"]
    (tmp_path / "contextual.json").write_text(json.dumps(state))
    resumed = measure(KINEMATIC, tmp_path, STUDY, resume=True)
    assert resumed["curve"] == report["curve"]


def test_an_older_finished_folder_resumes_without_redoing_its_fresh_searches(study, tmp_path):
    out, report = study
    old = tmp_path / "old"
    shutil.copytree(out, old)
    for path in [old / "study.json", *sorted((old / "fresh").glob("*.json"))]:
        blob = json.loads(path.read_text())
        recorded = blob if path.name == "study.json" else blob["settings"]
        del recorded["study"]["settings"]["exploration"]
        path.write_text(json.dumps(blob))
    state = json.loads((old / "contextual.json").read_text())
    del state["search"]["exploration"]
    (old / "contextual.json").write_text(json.dumps(state))
    before = {p.name: p.read_text() for p in (old / "fresh").glob("*.json")}
    resumed = measure(KINEMATIC, old, STUDY, resume=True)
    assert resumed["curve"] == report["curve"] and resumed["fresh"] == report["fresh"]
    # not one fresh search ran again: their files are as the older code left them
    assert {p.name: p.read_text() for p in (old / "fresh").glob("*.json")} == before


def test_the_exploration_option_reaches_the_study_and_a_resume_must_keep_it(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["contextual-goals", "--out", str(out), "--evaluator", "kinematic", "--budget", "30"]
    argv += ["--test-goals", "2", "--all-goals", "--no-fresh", "--quiet"]
    assert cli.main([*argv, "--exploration", "initial"]) == 0
    capsys.readouterr()
    recorded = json.loads((out / "study.json").read_text())
    assert recorded["study"]["settings"]["exploration"] == "initial"
    assert cli.main([*argv, "--resume"]) == 2  # the default, conditional, is another setting
    err = capsys.readouterr().err.strip()
    assert "other settings" in err and len(err.splitlines()) == 1, err


@pytest.fixture(scope="module")
def final_mm(study, tmp_path_factory):
    """The final mean tip distance (mm) of the study's budget for a seed, an exploration and
    an initial shape (the module's study is seed 0, conditional, goal-shaped)."""
    _, report = study
    out = tmp_path_factory.mktemp("explorations")
    finals = {(STUDY.seed, "conditional", KINEMATIC.initial_shape): report["curve"][-1]["mean_mm"]}

    def final(seed: int, exploration: str, shape: str = "goal") -> float:
        if (seed, exploration, shape) in finals:  # each measured once for the module
            return finals[seed, exploration, shape]
        settings = ContextualSettings(exploration=exploration)
        run = ContextualStudy(
            **{**STUDY.__dict__, "fresh": False, "seed": seed, "settings": settings}
        )
        config = KINEMATIC.replace(initial_shape=shape)
        other = measure(config, out / f"{exploration}{seed}{shape}", run)
        assert other["test_goals_m"] == report["test_goals_m"]
        finals[seed, exploration, shape] = other["curve"][-1]["mean_mm"]
        return finals[seed, exploration, shape]

    return final


def test_initial_draws_along_the_goals_directions_train_a_better_contextual_policy(final_mm):
    """Training on kinematics, 600 rollouts, 8 held-out goals: initial policies spread along
    the directions that move the goal (``search.initial``) against the paper's isotropic draws.
    Measured, the final mean (mm) goal-shaped / isotropic, seeds 0-7: 0.50 / 2.67,
    1.09 / 3.84, 0.81 / 4.61, 1.49 / 3.95, 0.47 / 1.64, 0.62 / 2.94, 0.86 / 3.16,
    0.67 / 1.60: every seed's ratio is at most 0.42, the sum of seeds 0-2's 0.22.  0.6 leaves
    room for another CPU's last bits; with the shape ignored the ratio is 1."""
    seeds = (0, 1, 2)
    shaped = sum(final_mm(seed, "conditional", "goal") for seed in seeds)
    isotropic = sum(final_mm(seed, "conditional", "isotropic") for seed in seeds)
    assert shaped < 0.6 * isotropic


def test_from_isotropic_draws_the_initial_spread_explores_better(final_mm):
    """Training on kinematics from the paper's isotropic initial draws, drawing around each
    goal's conditional mean with the samples' initial spread beats drawing from the conditional
    covariance (docs/contextual.md; from goal-shaped draws the two are about equal: 0.76 and
    0.81 mm over seeds 0-7).

    Measured at 600 rollouts, the final mean (mm) initial / conditional, seeds 0-7: 1.48 / 2.67,
    1.23 / 3.84, 3.25 / 4.61, 0.77 / 3.95, 1.16 / 1.64, 1.24 / 2.94, 0.73 / 3.16, 1.76 / 1.60.
    One seed alone can lose (seed 7), so the test sums three: over every three of the eight
    seeds the ratio of the sums is at most 0.79 (0.54 for seeds 0-2), so another CPU's last
    bits, which can send a run down another seed's path, still clear 0.85; with the option
    ignored the ratio is 1."""
    seeds = (0, 1, 2)
    initial = sum(final_mm(seed, "initial", "isotropic") for seed in seeds)
    conditional = sum(final_mm(seed, "conditional", "isotropic") for seed in seeds)
    assert initial < 0.85 * conditional


def test_when_the_curve_is_measured_does_not_change_the_training(study, tmp_path):
    _, report = study
    denser = ContextualStudy(**{**STUDY.__dict__, "every": 100, "fresh": False})
    other = measure(KINEMATIC, tmp_path, denser)
    assert [p["rollouts"] for p in other["curve"]] == [30, 100, 200, 300, 400, 500, 600]
    by_count = {p["rollouts"]: p for p in other["curve"]}
    for point in report["curve"]:
        assert by_count[point["rollouts"]]["per_goal_mm"] == point["per_goal_mm"]


def test_another_study_s_held_out_goals_are_measured_as_they_are(study, tmp_path):
    out, report = study
    small = ContextualStudy(**{**STUDY.__dict__, "budget": 100, "every": 50, "fresh": False})
    other = measure(KINEMATIC, tmp_path / "a", small, held_out=out / "held_out.json")
    assert other["test_goals_m"] == report["test_goals_m"]
    fewer = ContextualStudy(**{**small.__dict__, "test_goals": 3})
    with pytest.raises(UserInputError, match=r"allowed: \(3, 9\)"):
        measure(KINEMATIC, tmp_path / "b", fewer, held_out=out / "held_out.json")


def test_a_resume_with_other_settings_is_refused(study, tmp_path):
    out, _ = study
    other = ContextualStudy(**{**STUDY.__dict__, "radius": 0.01})
    with pytest.raises(UserInputError, match="other settings"):
        measure(KINEMATIC, out, other, resume=True)
    with pytest.raises(UserInputError, match="not empty"):
        measure(KINEMATIC, out, STUDY)


@pytest.mark.parametrize("study_json", ['{"study": null}', "[]", '{"study": {"settings": 3}}'])
def test_a_malformed_study_json_is_refused_as_other_settings(tmp_path, study_json):
    (tmp_path / "study.json").write_text(study_json)
    with pytest.raises(UserInputError, match="other settings"):
        measure(KINEMATIC, tmp_path, STUDY, resume=True)


def test_a_resume_with_another_evaluator_is_refused_on_one_line(study, capsys):
    """The folder's evaluator is not taken over silently from its config.json."""
    out, _ = study
    code = cli.main(["contextual-goals", "--out", str(out), "--resume", "--budget", "600"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "--evaluator kinematic (got physics)" in err


def test_new_goals_starts_from_the_contextual_policy(study, tmp_path):
    out, report = study
    goals = np.array(report["test_goals_m"])[:2]
    write_goals(tmp_path / "goals.npz", goals)
    measured = measure_new_goals(
        out, tmp_path / "goals.npz", tmp_path / "ng", NewGoalsSettings(iterations=0)
    )
    assert measured["settings"]["source_kind"] == "contextual"
    zero = [row["zero_rollouts"]["mean_distance_mm"] for row in measured["goals"]]
    # the same policy, rolled out once each: the curve's last point for those goals
    assert np.allclose(zero, report["curve"][-1]["per_goal_mm"][:2], rtol=0, atol=1e-9)


def test_held_out_goals_lie_in_the_arm_workspace():
    from stiffflop_learning.contextual import GoalFamily
    from stiffflop_learning.experiment.goals import goal_to_workspace
    from stiffflop_learning.experiment.rollouts.evaluators import experiment_arm
    from stiffflop_sim.probes.workspace import REACHED

    demo = demonstration(KINEMATIC)
    study = ContextualStudy(budget=600, test_goals=1, test_seed=1)
    family = GoalFamily(demo.goal, study.radius)
    goals, drawn, distances_mm = contextual_goals._held_out(KINEMATIC, demo, family, study)
    # seed 1: the first draw lies outside (its first tip 5.1 mm beyond), the second in
    assert drawn == 2 and goals.shape == (1, 9)
    assert max(distances_mm[0]) <= 1e3 * REACHED  # the kept goal's tips, as measured there
    _, controller, _ = experiment_arm(KINEMATIC)  # and the refused first draw, measured here
    first = family.draw(np.random.default_rng(np.random.SeedSequence(1)), 1)[0]
    assert goal_to_workspace(controller, first, demo.cc_retargeted).max() > 1e-3
    assert not np.array_equal(first, goals[0])


def test_bad_options_are_one_line_each(tmp_path, capsys):
    for argv, words in [
        (["--budget", "10"], "--budget 10"),
        (["--radius-mm", "0"], "--radius-mm 0"),
        (["--budget", "40", "--test-goals", "30"], "rollouts per fresh search"),
        (["--delta", "-1"], "delta=-1"),
        (["--every", "120"], "--every 120 is not a multiple of --batch 50"),
    ]:
        code = cli.main(["contextual-goals", "--out", str(tmp_path / "x"), *argv])
        err = capsys.readouterr().err.strip()
        assert code == 2 and words in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "x").exists()


def test_the_report_is_json_with_the_settings(study):
    out, report = study
    blob = json.loads((out / "report.json").read_text())
    assert blob["study"]["budget"] == 600 and blob["config"]["evaluator"] == "kinematic"
    assert blob["study"]["settings"]["delta"] == contextual_goals.ContextualSettings().delta
