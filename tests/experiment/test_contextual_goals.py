"""``stiffflop contextual-goals`` on the kinematic evaluator (the paper's model) at a small
budget: held-out goals beat the imitation at 0 rollouts, an interrupted run resumes to the same
numbers, and ``stiffflop new-goals`` starts from the contextual policy."""

from __future__ import annotations

import json

import numpy as np
import pytest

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
STUDY = ContextualStudy(budget=400, every=200, test_goals=8, fresh=True)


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
    assert sorted(curve) == [30, 200, 400]
    # measured: imitation 15.4 mm; the contextual policy 9.59 (30), 5.84 (200), 3.36 (400) mm
    assert curve[400] < 0.25 * imitation_mm
    assert curve[400] < 0.6 * curve[30]
    summary = report["summary"]
    assert summary["training_rollouts"] == 400 and summary["fresh_rollouts_per_goal"] == 50
    assert len(report["fresh"]) == 8 and all(r["rollouts"] == 50 for r in report["fresh"])


def test_an_interrupted_study_resumes_to_the_same_numbers(study, tmp_path):
    out, report = study
    part = ContextualStudy(**{**STUDY.__dict__, "budget": 200, "fresh": False})
    measure(KINEMATIC, tmp_path, part)  # stops at 200, as an interrupt after 200 would
    (tmp_path / "study.json").write_text((out / "study.json").read_text())  # the full study's
    resumed = measure(KINEMATIC, tmp_path, STUDY, resume=True)
    assert resumed["curve"] == report["curve"]
    assert resumed["fresh"] == report["fresh"]


def test_a_resume_with_other_settings_is_refused(study, tmp_path):
    out, _ = study
    other = ContextualStudy(**{**STUDY.__dict__, "radius": 0.01})
    with pytest.raises(UserInputError, match="other settings"):
        measure(KINEMATIC, out, other, resume=True)
    with pytest.raises(UserInputError, match="not empty"):
        measure(KINEMATIC, out, STUDY)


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


def test_bad_options_are_one_line_each(tmp_path, capsys):
    for argv, words in [
        (["--budget", "10"], "--budget 10"),
        (["--radius-mm", "0"], "--radius-mm 0"),
        (["--budget", "40", "--test-goals", "30"], "rollouts per fresh search"),
        (["--delta", "-1"], "delta=-1"),
    ]:
        code = cli.main(["contextual-goals", "--out", str(tmp_path / "x"), *argv])
        err = capsys.readouterr().err.strip()
        assert code == 2 and words in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "x").exists()


def test_the_report_is_json_with_the_settings(study):
    out, report = study
    blob = json.loads((out / "report.json").read_text())
    assert blob["study"]["budget"] == 400 and blob["config"]["evaluator"] == "kinematic"
    assert blob["study"]["settings"]["delta"] == contextual_goals.ContextualSettings().delta
