"""What the experiment and ``tip-errors`` show a reader: console summary and figures.

Two small kinematic experiments (1 run and 3 runs, 3 iterations; a few seconds each) feed the
summary and figure tests; the tip-error figures are drawn from a synthetic sweep record.
"""

from __future__ import annotations

import types

import numpy as np
import pytest
from matplotlib.collections import PolyCollection

from stiffflop_learning import pipeline
from stiffflop_learning.experiment import task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.outputs import figures
from stiffflop_learning.experiment.outputs.report import PAPER_CONVERGENCE_ITERATIONS, summary_text
from stiffflop_learning.experiment.rollouts.evaluators import evaluate_policy, make_evaluator
from stiffflop_learning.experiment.runner import ReproduceOptions, reproduce
from stiffflop_sim.probes.tip_error_figures import log_bins, write_tip_error_figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _experiment(out, runs: int) -> dict:
    config = ExperimentConfig(runs=runs, iterations=3, evaluator="kinematic", method="both")
    return reproduce(config, out, ReproduceOptions(workers=1, video=None, progress=False))


@pytest.fixture(scope="module")
def one_run(tmp_path_factory) -> tuple:
    out = tmp_path_factory.mktemp("one_run")
    return out, _experiment(out, runs=1)


@pytest.fixture(scope="module")
def three_runs(tmp_path_factory) -> tuple:
    out = tmp_path_factory.mktemp("three_runs")
    return out, _experiment(out, runs=3)


def _bands(fig) -> list[PolyCollection]:
    return [c for c in fig.axes[0].collections if isinstance(c, PolyCollection)]


# --- console summary ---------------------------------------------------------------------


def test_summary_of_one_run_has_no_lists_and_no_spread(one_run):
    _, report = one_run
    text = summary_text(report)
    assert "[" not in text and "+-" not in text
    conv = report["methods"]["rwr"]["runs"][0]["convergence_iteration"]
    final = report["methods"]["rwr"]["summary"]["final_reward_mean"]
    assert f"rwr: final reward {final:.3f}, mean tip distance " in text
    assert f"90 % of the final reward by iteration {conv}\n" in text


def test_summary_of_several_runs_gives_spread_median_and_count(three_runs):
    _, report = three_runs
    text = summary_text(report)
    assert "[" not in text
    summary = report["methods"]["rwr"]["summary"]
    conv = np.array(summary["convergence_iterations"])
    within = int(np.count_nonzero(conv <= PAPER_CONVERGENCE_ITERATIONS))
    assert within == round(3 * summary["fraction_converged_within_20"])
    assert (
        f"final reward {summary['final_reward_mean']:.3f} +- {summary['final_reward_std']:.3f} "
        "(3 runs)"
    ) in text
    assert (
        f"by iteration: median {np.median(conv):g}, {within} of 3 runs within 20 (mean curve: "
        f"{summary['mean_curve_convergence_iteration']})"
    ) in text
    assert "(worst run " in text


def test_summary_of_a_run_with_no_new_rollouts_gives_no_rate(one_run):
    _, report = one_run
    text = summary_text({**report, "simulated_rollouts": 0, "rollouts_per_second": None})
    assert text.splitlines()[-1] == (
        f"{report['rollouts']} rollouts on record, 0 simulated in {report['wall_time_s']:.1f} s"
    )


# --- convergence band ----------------------------------------------------------------------


def test_percentile_band_stays_in_the_rewards_range_where_mean_plus_std_does_not():
    rng = np.random.default_rng(0)
    curves = np.maximum.accumulate(rng.uniform(0.9, 1.0, (30, 12)), axis=1)
    curves[0] = 0.2  # one run that lags far behind: mean + std runs past the bound
    low, mid, high = figures.percentile_band(curves)
    assert np.all(curves.mean(axis=0) + curves.std(axis=0) > 1.0)
    assert np.all((0.0 <= low) & (low <= mid) & (mid <= high) & (high <= 1.0))


def test_percentile_band_is_the_10th_median_and_90th_percentile():
    curves = np.array([[0.0, 0.2], [0.5, 0.6], [1.0, 1.0]])
    low, mid, high = figures.percentile_band(curves)
    np.testing.assert_allclose(low, [0.1, 0.28])  # linear interpolation between the runs
    np.testing.assert_allclose(mid, [0.5, 0.6])
    np.testing.assert_allclose(high, [0.9, 0.92])


def test_percentile_band_of_one_run_is_that_run():
    curve = np.array([[0.3, 0.5, 0.7]])
    for part in figures.percentile_band(curve):
        np.testing.assert_array_equal(part, curve[0])


def test_convergence_band_lies_within_the_rewards_range(three_runs, tmp_path):
    _, report = three_runs
    fig = figures.plot_convergence(tmp_path / "convergence.png", report)
    bands = _bands(fig)
    assert len(bands) == len(report["methods"])  # one per method
    for band in bands:
        y = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
        assert y.min() >= 0.0 and y.max() <= 1.0
    assert "3 runs" in fig.axes[0].get_title()


@pytest.mark.parametrize("plot", [figures.plot_convergence, figures.plot_sample_efficiency])
def test_one_run_is_drawn_as_itself_without_a_band(one_run, tmp_path, plot):
    _, report = one_run
    fig = plot(tmp_path / "figure.png", report)
    assert _bands(fig) == []
    assert "1 run," in fig.axes[0].get_title()


def test_one_runs_convergence_curve_is_that_run(one_run, tmp_path):
    _, report = one_run
    fig = figures.plot_convergence(tmp_path / "convergence.png", report)
    rwr = next(line for line in fig.axes[0].lines if line.get_label().startswith("RWR"))
    run = report["methods"]["rwr"]["runs"][0]
    np.testing.assert_array_equal(rwr.get_ydata(), [it["reward"] for it in run["iterations"]])


@pytest.mark.parametrize("name", ["tips.png", "convergence.png", "sample_efficiency.png"])
def test_reproduce_writes_the_figures(three_runs, name):
    out, _ = three_runs
    data = (out / name).read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000  # an image, not a stub


# --- tips.png ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tips_figure(tmp_path_factory):
    config = ExperimentConfig(evaluator="kinematic")
    demo = task.demonstration(config)
    imitation = evaluate_policy(demo.policy, demo.decoder, make_evaluator(config, demo.goal))
    return figures.plot_tips(
        tmp_path_factory.mktemp("tips") / "tips.png",
        demo,
        imitation,
        imitation,
        "kinematic",
        demo_name=config.demo,
    )


def test_tips_panels_sit_side_by_side_without_a_gap(tips_figure):
    left, right = (ax.get_position() for ax in tips_figure.axes)
    gap_in = (right.x0 - left.x1) * tips_figure.get_figwidth()
    assert gap_in == pytest.approx(figures.GAP_IN, abs=0.01)
    assert left.y0 == pytest.approx(right.y0) and left.height == pytest.approx(right.height)


def test_tips_panels_keep_equal_aspect(tips_figure):
    for ax in tips_figure.axes:
        box = ax.get_position()
        width_mm, height_mm = np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim())
        box_ratio = (box.height * tips_figure.get_figheight()) / (
            box.width * tips_figure.get_figwidth()
        )
        assert box_ratio == pytest.approx(height_mm / width_mm, rel=1e-3)


def test_tips_z_axis_is_drawn_downwards_and_says_so(tips_figure):
    z_at_bottom, z_at_top = tips_figure.axes[0].get_ylim()  # the axis's (bottom, top) values
    assert z_at_bottom > 100.0 and z_at_top < 0.0  # the tip, ~140 mm below the base at 0
    assert "points down in the world" in tips_figure.axes[0].get_ylabel()


def test_tips_label_the_arm_shapes_and_every_goal(tips_figure):
    labels = [t.get_text() for t in tips_figure.legends[0].get_texts()]
    assert "octopus arm at t = 0.2, 0.5, 1" in labels
    for ax in tips_figure.axes:
        goal_labels = [t.get_text() for t in ax.texts]
        assert goal_labels == [f"t = {k:g}" for k in pipeline.GOAL_TIMES]
        assert all(t.get_zorder() > 5 for t in ax.texts)  # above the goal markers and curves


# --- tip-error figures ---------------------------------------------------------------------


def _sweep_record(n: int = 400) -> types.SimpleNamespace:
    """A synthetic sweep: the tip circles at 100 mm radius, 0.5 mm off its target."""
    time = np.linspace(0.0, 3.0, n)
    angle = 2 * np.pi * time / 3.0
    target = np.stack([0.1 * np.cos(angle), 0.1 * np.sin(angle), 0.072 + 0.0 * angle], -1)
    tip = target + np.array([0.0005, 0.0, 0.0])
    return types.SimpleNamespace(time=time, tip=tip, tip_target=target)


def test_log_bins_cover_the_errors_in_whole_decades():
    errors = np.array([2e-4, 3e-3, 0.08])
    edges = log_bins(errors)
    assert edges[0] == pytest.approx(1e-4) and edges[-1] == pytest.approx(0.1)
    assert edges.size == 3 * 5 + 1  # three decades, BINS_PER_DECADE each
    np.testing.assert_allclose(np.diff(np.log10(edges)), 0.2)


@pytest.mark.parametrize("bad", [0.0, -1e-3, np.nan, np.inf])
def test_log_bins_refuse_errors_a_log_axis_cannot_show(bad):
    with pytest.raises(ValueError, match="finite and > 0 mm"):
        log_bins(np.array([1e-3, bad]))


def test_tip_error_figures_are_written_as_pngs(tmp_path):
    errors = np.random.default_rng(0).lognormal(np.log(2e-3), 1.5, 100)
    written = write_tip_error_figures(tmp_path, errors, _sweep_record())
    names = ["static_errors.png", "sweep_error.png", "sweep_paths.png"]
    assert written == [tmp_path / name for name in names]
    for path in written:
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == names  # no temporary files left


def test_tip_error_figures_refuse_bad_errors_before_writing_anything(tmp_path):
    with pytest.raises(ValueError, match="finite and > 0 mm"):
        write_tip_error_figures(tmp_path, np.array([1e-3, np.nan]), _sweep_record())
    assert list(tmp_path.iterdir()) == []
