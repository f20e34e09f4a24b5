"""scripts/bench_all.py: the JSON it writes, on a tiny budget (correctness only, no timings)."""

import json

import numpy as np

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_sim.params import DEFAULT


def test_bench_all_writes_every_figure_as_a_ratio_beside_its_baseline(
    tmp_path, monkeypatch, load_script
):
    bench_all = load_script("bench_all")
    tiny = ExperimentConfig(n_initial=2, n_best=2)
    real_run_all = bench_all.run_all

    def run_tiny(**kwargs):
        return real_run_all(**kwargs, config=tiny, vector=(2, 3), batch_sizes=(2,))

    monkeypatch.setattr(bench_all, "run_all", run_tiny)
    out = tmp_path / "bench.json"
    argv = ["--out", str(out), "--seconds", "0.05", "--repeats", "1", "--iterations", "1"]
    assert bench_all.main([*argv, "--rollouts", "1", "--kinematic", "3"]) == 0
    report = json.loads(out.read_text())
    assert report["format"] == bench_all.SCHEMA and report["version"] == bench_all.SCHEMA_VERSION
    steps = round(0.05 / DEFAULT.sim.timestep)  # --seconds 0.05 of the model's step
    assert (
        report["bare_mj_step"]["steps"] == steps and report["bare_mj_step"]["steps_per_second"] > 0
    )
    assert 0 < report["controlled"]["ratio_controlled_total_to_bare_c"]
    assert 0 < report["controlled"]["ratio_controlled_total_to_replay_c"]
    assert report["controlled"]["replay_matches_record"] is True  # the baseline: its own steps
    per_rollout = bench_all.steps_per_rollout(tiny, bench_all.model_module.load_model())
    assert per_rollout == round((0.3 + 2.0 + 0.01) / DEFAULT.sim.timestep)  # settle, motion, tail
    rollouts = report["rollouts"]
    assert rollouts["rollouts"] == 1 and rollouts["steps"] == per_rollout
    assert 0 < rollouts["efficiency"] and rollouts["wall_time_s"] > 0
    assert rollouts["replay_matches_record"] is True and rollouts["own_steps_over_bare"] > 0
    assert np.isclose(
        rollouts["efficiency_own_steps"], rollouts["efficiency"] * rollouts["own_steps_over_bare"]
    )
    search = report["search"]
    # a budget of 2 + 1 rollouts; one of them may be the demonstration's (the imitation's run)
    assert 2 <= search["rollouts"] <= 3 and search["steps"] == search["rollouts"] * per_rollout
    assert search["reproduce_wall_time_s"] >= search["search_wall_time_s"] > 0
    assert 0 < search["efficiency_whole_command"] <= search["efficiency"]
    batched = report["batched_rollouts"]
    assert [(c["nsim"], c["nthread"]) for c in batched["cases"]] == [(2, 1), (2, 2)]
    for case in batched["cases"]:  # each batch's goals those of its rollouts one at a time
        assert case["same_goals_as_one_at_a_time"] is True and case["rollouts_per_second"] > 0
        assert np.isclose(
            case["efficiency_own_steps"], case["efficiency"] * rollouts["own_steps_over_bare"]
        )
    assert report["kinematic"]["stacked_rollouts_per_second"] > 0
    assert "thirty_runs" not in report  # only with --thirty-runs
    unjammed = report["unjammed_step"]
    assert unjammed["actuators"] == 153 and unjammed["actuators_without_jamming"] == 9
    assert unjammed["disabled_over_enabled"] > 0 and unjammed["removed_over_enabled"] > 0
    vector = report["vector_env"]
    assert vector["num_envs"] == 2 and vector["steps"] == 3
    assert vector["batched_over_sync"] > 0 and vector["batched_over_bound"] > 0
    assert report["kinematic"]["rollouts"] == 3 and report["kinematic"]["rollouts_per_second"] > 0
    gmr = report["gmr"]
    assert gmr["queries"] == 2500 and gmr["components"] == 3
    assert gmr["with_covariances_s"] > 0 and gmr["means_only_conditioned_s"] > 0
    if gmr["gmr_package"] is not None:  # the same means as the package's, to round-off
        assert gmr["gmr_package"]["max_abs_difference_of_means"] < 1e-10
        assert np.isfinite(gmr["gmr_package"]["ratio_means_to_package_means"])
