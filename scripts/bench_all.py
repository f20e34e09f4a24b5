"""Every throughput figure of issue 10 in one process, written to one JSON (``--out``).

The machine is shared and noisy, so each figure is a ratio to a baseline timed in the same
process, right before and right after it (bare ``mj_step`` over the same number of steps), and
the two baseline timings are kept beside it.  Beside each wall-time efficiency, where it can
be had, is the same ratio in this process's CPU time (``*_cpu``): on a machine shared with
other jobs, less disturbed by them.

- ``bare_mj_step``: steps/s of ``mj_step(model, data, nstep)`` on the default scene;
- ``controlled``: ``stiffflop_sim.probes.bench.run_benchmark`` (the controlled loop and the whole
  ``stiffflop_sim.run.run``, record included, against bare ``mj_step``);
- ``rollouts``: physics rollouts of the experiment as a search's workers run them
  (``PhysicsEvaluator.with_records(False)``), policy decoding included: efficiency = bare
  ``mj_step`` time of their steps / their wall time; ``efficiency_own_steps`` = the same with
  the baseline of their own steps: each rollout's recorded steps replayed in C
  (``bench.replay_c``, bitwise) cost ``own_steps_over_bare`` times the bare ones (a moving arm
  costs more per step than the baseline's arm at rest: physics, not overhead);
- ``search``: ``stiffflop_learning.experiment.runner.reproduce`` with one run, a small iteration
  count and one worker: efficiency = bare ``mj_step`` time of the search's steps / the search's wall
  time (and / the whole command's, demonstration, report and figures included);
  ``efficiency_own_steps`` applies the rollouts' own-steps factor to it (the search's policies are
  others, drawn from the same distribution);
- ``unjammed_step``: bare ``mj_step`` with the jamming actuators disabled (what a run that does
  not jam steps, ``run.simulate.jamming_disabled``) and with them removed from the model, each
  over the same steps with them enabled, alternated ``repeats`` times, in CPU time;
- ``vector_env``: ``make_vec("StiffFlop/Reach-v0", num_envs=N)`` (``rl.vector.BatchedReach``,
  one ``mujoco.batch.Batch`` on ``nthread`` threads) against Gymnasium's sync vector env of the
  same N, side by side on the same seeded random actions, and against the bare-physics bound:
  N arms of 8 bare ``mj_step`` per agent step, spread over the threads (``bare_mj_step``'s one
  core times ``nthread``);
- ``batched_rollouts``: the same rollouts as batches (``evaluators.evaluate_batch``: one
  ``mujoco.batch.Batch``, one batched controller update per control instant) of ``nsim`` arms
  on ``nthread`` threads, each against one core's bare ``mj_step`` over the batch's steps
  times ``nthread`` (the bare-physics bound on that many cores) and, with ``rollouts``'
  own-steps factor, against the rollouts' own steps; with the one-at-a-time rollouts' speed
  timed beside it (``over_one_at_a_time``, same policies, one thread);
- ``thirty_runs`` (``--thirty-runs``, ~5 min): the wall time of ``stiffflop reproduce --runs 30
  --workers 2 --no-video``'s search, and its summary (the batched pool of this tree);
- ``kinematic``: rollouts/s of the kinematic evaluator on one core (decoding included), one
  at a time and as one stack (``evaluate_batch``);
- ``gmr``: 2,500 queries of a 3-component GMM (2 inputs, 4 outputs) with covariances, and
  means alone, against the ``gmr`` package's means if it is installed.

Usage: .venv/bin/python scripts/bench_all.py --out bench_all.json [--iterations 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import sys
import tempfile
import time

import mujoco
import numpy as np
from threadpoolctl import threadpool_limits

from stiffflop_learning.experiment import runner, task
from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.rollouts.evaluators import (
    evaluate_batch,
    evaluate_policy,
    make_evaluator,
)
from stiffflop_learning.gmm import GMM
from stiffflop_learning.gmr import condition as gmr_condition
from stiffflop_learning.gmr import gmr as gmr_query
from stiffflop_sim.atomic import atomic_write_text
from stiffflop_sim.model import generator as model_module
from stiffflop_sim.probes import bench

SCHEMA = "stiffflop-bench-all"
SCHEMA_VERSION = 1
POLICY_SPREAD = 0.03  # the search's initial spread (ExperimentConfig.initial_spread)


def bare_seconds(model: mujoco.MjModel, n_steps: int) -> float:
    """Wall time of ``n_steps`` bare ``mj_step`` (C loop) from ``bench.bare_start``."""
    return n_steps / bench.bare_c(model, mujoco.MjData(model), n_steps)


def _bracketed(model, n_steps: int, work) -> dict:
    """Time ``work()`` between two bare ``mj_step`` timings of ``n_steps``; the efficiency is
    their mean over the work's wall time."""
    before_cpu = time.process_time()
    before = bare_seconds(model, n_steps)
    start, start_cpu = time.perf_counter(), time.process_time()
    result = work()
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    after_cpu = time.process_time()
    after = bare_seconds(model, n_steps)
    bare_cpu = 0.5 * (start_cpu - before_cpu + time.process_time() - after_cpu)
    bare = 0.5 * (before + after)
    return {
        "wall_time_s": wall,
        "bare_mj_step_s_before": before,
        "bare_mj_step_s_after": after,
        "efficiency": bare / wall,
        # CPU time of this process alone: on a shared machine, less disturbed by the others
        "cpu_time_s": cpu,
        "efficiency_cpu": bare_cpu / cpu,
        "result": result,
    }


def unjammed_gain(model: mujoco.MjModel, n_steps: int, repeats: int) -> dict:
    """Speed of bare ``mj_step`` with the jamming group disabled, and removed, over enabled."""
    from stiffflop_sim.model.actuators import JAMMING_GROUP
    from stiffflop_sim.model.resources import SCENE_XML

    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    for actuator in [a for a in spec.actuators if a.group == JAMMING_GROUP]:
        spec.delete(actuator)
    removed = spec.compile()

    def cpu_rate(m: mujoco.MjModel) -> float:
        data = mujoco.MjData(m)
        bench.bare_start(m, data)
        start = time.process_time()
        mujoco.mj_step(m, data, nstep=n_steps)
        return n_steps / max(time.process_time() - start, 1e-9)

    disabled, gone = [], []
    for _ in range(repeats):
        model.opt.disableactuator = 0
        enabled = cpu_rate(model)
        model.opt.disableactuator = 1 << JAMMING_GROUP
        disabled.append(cpu_rate(model) / enabled)
        model.opt.disableactuator = 0
        gone.append(cpu_rate(removed) / enabled)
    return {
        "steps": n_steps,
        "repeats": repeats,
        "disabled_over_enabled": float(np.median(disabled)),
        "removed_over_enabled": float(np.median(gone)),
        "actuators": int(model.nu),
        "actuators_without_jamming": int(removed.nu),
    }


def vector_env_rate(num_envs: int, n_steps: int, nthread: int) -> dict:
    """Agent steps/s of the batched vector env and of the sync one (module docstring)."""
    import gymnasium

    import stiffflop_sim.rl.gym_envs  # noqa: F401  (registers StiffFlop/*)

    rates = {}
    for mode in ("batched", "sync"):
        extra = {"nthread": nthread} if mode == "batched" else {"vectorization_mode": "sync"}
        envs = gymnasium.make_vec("StiffFlop/Reach-v0", num_envs=num_envs, **extra)
        envs.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, (n_steps, *envs.action_space.shape))
        envs.step(actions[0])  # the first step's one-off costs out of the timing
        start = time.perf_counter()
        for action in actions[1:]:
            envs.step(action)
        rates[mode] = num_envs * (n_steps - 1) / (time.perf_counter() - start)
        envs.close()
    model = model_module.load_model()
    bare = bare_seconds(model, 2000) / 2000  # s per bare step, one core
    bound = nthread / (8 * bare)  # agent steps/s: 8 physics steps each, nthread cores
    return {
        "num_envs": num_envs,
        "nthread": nthread,
        "steps": n_steps,
        "batched_agent_steps_per_second": rates["batched"],
        "sync_agent_steps_per_second": rates["sync"],
        "batched_over_sync": rates["batched"] / rates["sync"],
        "bare_physics_bound_agent_steps_per_second": bound,
        "batched_over_bound": rates["batched"] / bound,
    }


def steps_per_rollout(config: ExperimentConfig, model: mujoco.MjModel) -> int:
    """Physics steps of one rollout: the settle, the movement and its tail."""
    timestep = model.opt.timestep if config.timestep is None else config.timestep
    settle = int(round(config.settle / timestep))
    return settle + int(round((config.motion_duration + config.tail) / timestep))


def _policies(demo, n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [demo.policy + POLICY_SPREAD * rng.standard_normal(demo.policy.size) for _ in range(n)]


def own_steps_factor(config: ExperimentConfig, model, demo, policies) -> dict:
    """What the rollouts' own steps cost in C against the bare baseline's: each rollout run
    again with its record, its recorded steps replayed by ``bench.replay_c`` (bitwise: the
    record's qpos) right after bare ``mj_step`` over as many steps (the ratio of the two, median
    over the rollouts, so that the machine's load cancels), its unrecorded settle counted at the
    bare cost (at rest, as the baseline).  ``factor``: own-steps time / bare time per rollout."""
    evaluator = make_evaluator(config, demo.goal).with_records(True)
    evaluator.setup()
    data = mujoco.MjData(model)
    per_rollout = steps_per_rollout(config, model)
    ratios, recorded, matches = [], [], []
    for policy in policies:
        record = evaluate_policy(policy, demo.decoder, evaluator).record
        n = len(record.ctrl)
        bare = bench.bare_c(model, data, n)
        rate, match = bench.replay_c(model, record, data)
        ratios.append(bare / rate)
        recorded.append(n)
        matches.append(match)
    ratio, n = float(np.median(ratios)), float(np.mean(recorded))
    return {
        "factor": (per_rollout - n + ratio * n) / per_rollout,
        "replay_over_bare_recorded_steps": ratio,
        "replay_matches_record": all(matches),
    }


def rollout_efficiency(config: ExperimentConfig, model, n_rollouts: int) -> dict:
    demo = task.demonstration(config)
    evaluator = make_evaluator(config, demo.goal).with_records(False)
    evaluator.setup()
    policies = _policies(demo, n_rollouts)
    n_steps = n_rollouts * steps_per_rollout(config, model)
    with threadpool_limits(1):
        evaluate_policy(policies[0], demo.decoder, evaluator)  # warm: imports, first calls
        timed = _bracketed(
            model, n_steps, lambda: [evaluate_policy(p, demo.decoder, evaluator) for p in policies]
        )
        own = own_steps_factor(config, model, demo, policies)
    timed.pop("result")
    return {
        "rollouts": n_rollouts,
        "steps": n_steps,
        **timed,
        "own_steps_over_bare": own["factor"],
        "replay_over_bare_recorded_steps": own["replay_over_bare_recorded_steps"],
        "efficiency_own_steps": timed["efficiency"] * own["factor"],
        "replay_matches_record": own["replay_matches_record"],
    }


def batched_rollouts(config: ExperimentConfig, model, sizes, threads, own_factor: float) -> dict:
    """Rollouts/s of batches of ``sizes`` arms on ``threads`` threads (module docstring)."""
    demo = task.demonstration(config)
    evaluator = make_evaluator(config, demo.goal).with_records(False)
    evaluator.setup()
    per_rollout = steps_per_rollout(config, model)
    cases = []
    with threadpool_limits(1):
        evaluate_batch(_policies(demo, 2, seed=7), demo.decoder, evaluator)  # warm
        for nsim in sizes:
            policies = _policies(demo, nsim, seed=nsim)
            one = _bracketed(
                model,
                nsim * per_rollout,
                lambda p=policies: [evaluate_policy(x, demo.decoder, evaluator) for x in p],
            )
            for nthread in threads:
                timed = _bracketed(
                    model,
                    nsim * per_rollout,
                    lambda p=policies, n=nthread: evaluate_batch(
                        p, demo.decoder, evaluator, nthread=n
                    ),
                )
                same = all(
                    np.array_equal(a.goal, b.goal)
                    for a, b in zip(timed.pop("result"), one["result"], strict=True)
                )
                efficiency = timed["efficiency"] / nthread  # against nthread cores' bare physics
                cases.append(
                    {
                        "nsim": nsim,
                        "nthread": nthread,
                        "rollouts_per_second": nsim / timed["wall_time_s"],
                        "wall_time_s": timed["wall_time_s"],
                        "efficiency": efficiency,
                        "efficiency_own_steps": efficiency * own_factor,
                        "efficiency_cpu": timed["efficiency_cpu"],
                        "over_one_at_a_time": one["wall_time_s"] / timed["wall_time_s"],
                        "one_at_a_time_efficiency": one["efficiency"],
                        "same_goals_as_one_at_a_time": same,
                    }
                )
    return {"steps_per_rollout": per_rollout, "cases": cases}


def thirty_runs(config: ExperimentConfig) -> dict:
    """``reproduce --runs 30 --workers 2 --no-video``: its search's wall time and summary."""
    config = dataclasses.replace(config, runs=30)
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        options = runner.ReproduceOptions(workers=2, force=True, video=None, progress=False)
        report = runner.reproduce(config, out, options)
        wall = time.perf_counter() - started
    method = config.methods[0]
    timing = report["timing"][method]
    return {
        "runs": 30,
        "workers": 2,
        "reproduce_wall_time_s": wall,
        "search_wall_time_s": timing["wall_time_s"],
        "rollouts": int(timing["rollouts"]),
        "summary": report["methods"][method]["summary"],
    }


def search_efficiency(config: ExperimentConfig, model) -> dict:
    """A 1-worker ``reproduce``: its search's rollouts against bare ``mj_step`` per step, timed
    right before and right after it (over the steps of the search's budget)."""
    task.demonstration(config)  # built once per process, as in any long-lived session
    per_rollout = steps_per_rollout(config, model)
    n_expected = config.budget * per_rollout
    cpu = time.process_time()
    before = bare_seconds(model, n_expected) / n_expected
    before_cpu = (time.process_time() - cpu) / n_expected
    with tempfile.TemporaryDirectory() as out:
        started, cpu = time.perf_counter(), time.process_time()
        options = runner.ReproduceOptions(workers=1, force=True, video=None, progress=False)
        summary = runner.reproduce(config, out, options)
        total_wall, total_cpu = time.perf_counter() - started, time.process_time() - cpu
    cpu = time.process_time()
    after = bare_seconds(model, n_expected) / n_expected
    after_cpu = (time.process_time() - cpu) / n_expected
    timing = summary["timing"][config.methods[0]]
    n_steps = int(timing["rollouts"]) * per_rollout
    bare = 0.5 * (before + after) * n_steps
    return {
        "iterations": config.iterations,
        "rollouts": int(timing["rollouts"]),
        "steps": n_steps,
        "search_wall_time_s": timing["wall_time_s"],
        "reproduce_wall_time_s": total_wall,
        "bare_mj_step_s_per_step_before": before,
        "bare_mj_step_s_per_step_after": after,
        "efficiency": bare / timing["wall_time_s"],
        "efficiency_whole_command": bare / total_wall,
        "reproduce_cpu_time_s": total_cpu,
        "efficiency_whole_command_cpu": 0.5 * (before_cpu + after_cpu) * n_steps / total_cpu,
    }


def kinematic_rate(config: ExperimentConfig, n_rollouts: int) -> dict:
    config = dataclasses.replace(config, evaluator="kinematic")
    demo = task.demonstration(config)
    evaluator = make_evaluator(config, demo.goal)
    policies = _policies(demo, n_rollouts, seed=1)
    with threadpool_limits(1):
        evaluate_policy(policies[0], demo.decoder, evaluator)
        start = time.perf_counter()
        for policy in policies:
            evaluate_policy(policy, demo.decoder, evaluator)
        wall = time.perf_counter() - start
        start = time.perf_counter()
        evaluate_batch(policies, demo.decoder, evaluator)
        stacked = time.perf_counter() - start
    return {
        "rollouts": n_rollouts,
        "wall_time_s": wall,
        "rollouts_per_second": n_rollouts / wall,
        "stacked_rollouts_per_second": n_rollouts / stacked,
        "stacked_over_one_at_a_time": wall / stacked,
    }


def _gmm(seed: int = 0) -> GMM:
    """3 components over 6 dims (2 in, 4 out), random means and well-conditioned covariances."""
    rng = np.random.default_rng(seed)
    mix = rng.standard_normal((3, 6, 6))
    covariances = mix @ np.swapaxes(mix, 1, 2) / 6 + 0.5 * np.eye(6)
    priors = np.array([0.5, 0.3, 0.2])
    return GMM.from_parameters(priors, rng.standard_normal((3, 6)), covariances)


def _best_of(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def gmr_timing(n_queries: int = 2500, repeats: int = 20) -> dict:
    gmm = _gmm()
    x_in = np.random.default_rng(1).uniform(-2, 2, (n_queries, 2))
    in_dims, out_dims = [0, 1], [2, 3, 4, 5]
    with threadpool_limits(1):
        with_cov = _best_of(lambda: gmr_query(gmm, x_in, in_dims, out_dims), repeats)
        conditioned = gmr_condition(gmm, in_dims, out_dims)
        means_only = _best_of(lambda: conditioned.mean(x_in), repeats)
        out = {
            "queries": n_queries,
            "components": 3,
            "with_covariances_s": with_cov,
            "means_only_conditioned_s": means_only,
            "gmr_package": None,
        }
        try:
            import gmr as gmr_package
        except ImportError:
            return out
        other = gmr_package.GMM(
            n_components=3, priors=gmm.priors, means=gmm.means, covariances=gmm.covariances
        )
        package = _best_of(lambda: other.predict(np.array(in_dims), x_in), repeats)
        difference = np.abs(other.predict(np.array(in_dims), x_in) - conditioned.mean(x_in)).max()
    out["gmr_package"] = {
        "version": getattr(gmr_package, "__version__", None),
        "means_s": package,
        "max_abs_difference_of_means": float(difference),
        "ratio_with_covariances_to_package_means": with_cov / package,
        "ratio_means_to_package_means": means_only / package,
    }
    return out


def run_all(
    *,
    seconds: float = 3.0,
    repeats: int = 3,
    iterations: int = 10,
    n_rollouts: int = 10,
    n_kinematic: int = 2000,
    config: ExperimentConfig | None = None,
    vector: tuple[int, int] = (64, 40),
    batch_sizes: tuple = (1, 4, 16, 32),
    batch_threads: tuple = (1, 2),
    thirty: bool = False,
) -> dict:
    """Every figure, in one process (module docstring); returns the JSON document."""
    model = model_module.load_model()
    config = ExperimentConfig() if config is None else config
    search_config = dataclasses.replace(config, runs=1, iterations=iterations, method="rwr")
    n_bare = int(round(seconds / model.opt.timestep))
    bare = [bare_seconds(model, n_bare) for _ in range(repeats)]
    rollouts = rollout_efficiency(config, model, n_rollouts)
    search = search_efficiency(search_config, model)
    batched = batched_rollouts(
        config, model, batch_sizes, batch_threads, rollouts["own_steps_over_bare"]
    )
    document = {
        "format": SCHEMA,
        "version": SCHEMA_VERSION,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "bare_mj_step": {
            "steps": n_bare,
            "steps_per_second": n_bare / float(np.median(bare)),
            "samples_s": bare,
        },
        "controlled": bench.run_benchmark(model, seconds=seconds, repeats=repeats),
        "rollouts": rollouts,
        "search": {
            **search,
            # the rollouts' own-steps factor, measured on the rollouts above (other policies)
            "efficiency_own_steps": search["efficiency"] * rollouts["own_steps_over_bare"],
        },
        "batched_rollouts": batched,
        "unjammed_step": unjammed_gain(model, min(n_bare, 2000), max(repeats, 1) * 7),
        "vector_env": vector_env_rate(*vector, nthread=os.cpu_count() or 1),
        "kinematic": kinematic_rate(config, n_kinematic),
        "gmr": gmr_timing(),
    }
    if thirty:
        document["thirty_runs"] = thirty_runs(config)
    return document


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="the JSON file to write")
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated s per bare timing")
    parser.add_argument("--repeats", type=int, default=3, help="timings per controlled case")
    parser.add_argument("--iterations", type=int, default=10, help="search iterations")
    parser.add_argument("--rollouts", type=int, default=10, help="rollouts of the slim evaluator")
    parser.add_argument("--kinematic", type=int, default=2000, help="kinematic rollouts")
    parser.add_argument(
        "--thirty-runs", action="store_true", help="also time the 30-run experiment (~5 min)"
    )
    args = parser.parse_args(argv)
    report = run_all(
        seconds=args.seconds,
        repeats=args.repeats,
        iterations=args.iterations,
        n_rollouts=args.rollouts,
        n_kinematic=args.kinematic,
        thirty=args.thirty_runs,
    )
    path = pathlib.Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(report, indent=2) + "\n")
    print(
        f"controlled_total/bare {report['controlled']['ratio_controlled_total_to_bare_c']:.3f}, "
        f"(own steps {report['controlled']['ratio_controlled_total_to_replay_c']:.3f}), "
        f"rollout efficiency {report['rollouts']['efficiency']:.3f} "
        f"(own steps {report['rollouts']['efficiency_own_steps']:.3f}), "
        f"search efficiency {report['search']['efficiency']:.3f} "
        f"(own steps {report['search']['efficiency_own_steps']:.3f}), "
        f"kinematic {report['kinematic']['rollouts_per_second']:.0f}/s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
