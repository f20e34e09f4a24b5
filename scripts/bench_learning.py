"""Issue 10, items 4 and 5: the learning side's speed, before and after, in one JSON (``--out``).

Figures (one thread: run under ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1``):

- ``kinematic``: rollouts per second of ``evaluate_policy`` with the kinematic evaluator, the
  experiment's own chain (policy -> DS-GMR -> retargeting -> CC kinematics -> tip -> reward) on
  ``n`` policies drawn around the demonstration's (the search's 0.03 natural-scale spread);
  ``per_cpu_s`` counts this thread's CPU time, ``per_wall_s`` wall time;
- ``kinematic_batched`` (where the tree has ``kinematic_stack``: in
  ``stiffflop_learning.experiment.rollouts``, in ``stiffflop_learning.experiment`` in older trees,
  named ``kinematic`` in older ones still): the same policies one at a time and through
  ``evaluate_policies`` in stacks of
  ``BATCH_SIZES`` (20: the search's initial batch, ``ExperimentConfig.n_initial``; 100), the
  three timed in turn in each repeat (side by side under the same load), with the speed-ups
  (batched rollouts/s over one-at-a-time rollouts/s) and the largest differences of cc, tip
  paths, goals and rewards between the two;
- ``dsgmr_integrate``: ``stiffflop_learning.dsgmr._integrate`` on the experiment's grid (51 times,
  4 substeps, 49 links x 4 channels); the first call apart (where the tree caches the linear
  map of eq. (4), it is cleared first, so the first call builds it);
- ``gmr``: 2,500 queries of a 3-component GMM (2 inputs, 4 outputs) with covariances
  (``stiffflop_learning.gmr.gmr``), and, where the tree has them, conditioned once (``condition``:
  ``predict`` and ``mean``); the ``gmr`` PyPI package (a benchmark-only dependency, not in
  pyproject) on the same queries: ``GMM.predict`` (means) and, per query,
  ``condition(...).to_mvn()`` (mean and total covariance) on the first 250 queries.

The machine may be shared, so each figure is the best of ``--repeats`` timings, and
``--baseline REV`` times the tree of a git revision (``git archive`` of ``stiffflop_learning`` and
``stiffflop_sim`` into a temporary folder) in a child process, alternating with this tree,
``--rounds`` times each (``--baseline-tree DIR``: a prepared folder instead, e.g. this tree with
some files reverted); the JSON keeps every round, the medians, the ratios after / before
and the largest differences of the decoded module variables, tip paths and rewards between
the two trees on the same policies.

Usage: OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python scripts/bench_learning.py \
    --out bench_learning.json [--baseline 723b97b] [--rollouts 500] [--rounds 3]
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from stiffflop_sim.atomic import atomic_write_text

REPO = pathlib.Path(__file__).resolve().parents[1]
SPREAD = 0.03  # ExperimentConfig.initial_spread: the policies a search starts from
N_QUERIES = 2500  # issue 10, item 5
PACKAGE_COV_QUERIES = 250  # the gmr package conditions one query at a time
BATCH_SIZES = (
    20,
    100,
)  # the search's initial batch (ExperimentConfig.n_initial) and a larger stack


def cpu_and_wall(work, repeats: int) -> tuple[float, float]:
    """Best CPU time (this thread) and best wall time of ``work()`` over ``repeats``."""
    cpu, wall = np.inf, np.inf
    for _ in range(repeats):
        c0, w0 = time.thread_time(), time.perf_counter()
        work()
        cpu, wall = min(cpu, time.thread_time() - c0), min(wall, time.perf_counter() - w0)
    return cpu, wall


def _experiment_module(*names: str):
    """The first of ``stiffflop_learning.experiment.<name>`` this tree has (the experiment's
    modules moved into subpackages: ``rollouts.evaluators`` was ``evaluators``), or None."""
    for name in names:
        full = f"stiffflop_learning.experiment.{name}"
        try:
            found = importlib.util.find_spec(full) is not None
        except ModuleNotFoundError:  # a subpackage this tree does not have
            found = False
        if found:
            return importlib.import_module(full)
    return None


def kinematic(n_rollouts: int, repeats: int) -> tuple[dict, dict]:
    from stiffflop_learning.experiment import task
    from stiffflop_learning.experiment.config import ExperimentConfig

    evaluators = _experiment_module("rollouts.evaluators", "evaluators")

    config = ExperimentConfig()
    demo = task.demonstration(config)
    evaluator = evaluators.KinematicEvaluator(demo.goal, config)
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((n_rollouts, demo.policy.size))
    policies = demo.policy + SPREAD * demo.natural_scale * noise
    evaluators.evaluate_policy(policies[0], demo.decoder, evaluator)  # warm caches

    def run():
        return [evaluators.evaluate_policy(theta, demo.decoder, evaluator) for theta in policies]

    cpu, wall = cpu_and_wall(run, repeats)
    rollouts = run()
    arrays = {
        "cc": np.stack([demo.decoder.cc(theta) for theta in policies]),
        "tip_path": np.stack([r.tip_path for r in rollouts]),
        "reward": np.array([r.reward for r in rollouts]),
    }
    figures = {
        "rollouts": n_rollouts,
        "failed": int(sum(not r.ok for r in rollouts)),
        "cpu_s": cpu,
        "wall_s": wall,
        "per_cpu_s": n_rollouts / cpu,
        "per_wall_s": n_rollouts / wall,
    }
    return figures, arrays


def kinematic_batched(n_rollouts: int, repeats: int) -> dict | None:
    # its name now, and in older trees
    kinematic = _experiment_module("rollouts.kinematic_stack", "kinematic_stack", "kinematic")
    if kinematic is None:
        return None  # a tree from before the batched path
    from stiffflop_learning.experiment import task
    from stiffflop_learning.experiment.config import ExperimentConfig

    evaluators = _experiment_module("rollouts.evaluators", "evaluators")

    config = ExperimentConfig()
    demo = task.demonstration(config)
    evaluator = evaluators.KinematicEvaluator(demo.goal, config)
    noise = np.random.default_rng(0).standard_normal((n_rollouts, demo.policy.size))
    policies = demo.policy + SPREAD * demo.natural_scale * noise  # those of ``kinematic``

    def one_at_a_time():
        return [evaluators.evaluate_policy(theta, demo.decoder, evaluator) for theta in policies]

    def batched(size):
        stacks = [policies[i : i + size] for i in range(0, n_rollouts, size)]
        return [r for p in stacks for r in kinematic.evaluate_policies(p, demo.decoder, evaluator)]

    works = {"one_at_a_time": one_at_a_time}
    works.update({f"batch_{size}": lambda s=size: batched(s) for size in BATCH_SIZES})
    for work in works.values():
        work()  # warm caches
    best = {name: [np.inf, np.inf] for name in works}
    for _ in range(repeats):  # in turn, so that all three see the same load
        for name, work in works.items():
            cpu, wall = cpu_and_wall(work, 1)
            best[name] = [min(best[name][0], cpu), min(best[name][1], wall)]
    out = {"rollouts": n_rollouts, "chunk": kinematic.DEFAULT_CHUNK}
    for name, (cpu, wall) in best.items():
        out[name] = {
            "cpu_s": cpu,
            "wall_s": wall,
            "per_cpu_s": n_rollouts / cpu,
            "per_wall_s": n_rollouts / wall,
        }
    out["speedup_cpu"] = {n: best["one_at_a_time"][0] / best[n][0] for n in works if n[0] == "b"}
    out["speedup_wall"] = {n: best["one_at_a_time"][1] / best[n][1] for n in works if n[0] == "b"}
    single, stacked = one_at_a_time(), batched(max(BATCH_SIZES))
    cc, decoded = kinematic._decode(policies, demo.decoder)
    expected = np.stack([demo.decoder.cc(theta) for theta in policies[decoded]])
    out["failed"] = [int(sum(not r.ok for r in rs)) for rs in (single, stacked)]
    out["decoded_alone"] = int(np.count_nonzero(~decoded))  # left to the one-at-a-time path
    pairs = list(zip(single, stacked, strict=True))
    out["max_abs_differences"] = {
        "cc": float(np.abs(cc - expected).max()),
        **{
            name: float(max(np.abs(getattr(a, name) - getattr(b, name)).max() for a, b in pairs))
            for name in ("tip_path", "goal", "distances", "reward")
        },
    }
    return out


def dsgmr_integrate(repeats: int) -> dict:
    from stiffflop_learning import dsgmr

    rng = np.random.default_rng(2)
    fine_nodes = getattr(dsgmr, "fine_nodes", None) or dsgmr._fine_nodes  # older trees: private
    t_nodes = fine_nodes(np.linspace(0.0, 1.0, 51), 4)
    y = rng.standard_normal((t_nodes.size, 49, 4))
    x0, xd0 = y[0], np.zeros_like(y[0])
    kp = 400.0  # stiffflop_learning.pipeline.KP

    def run():
        return dsgmr._integrate(y, t_nodes, 4, x0, xd0, kp, dsgmr.critical_damping(kp), None)

    if hasattr(dsgmr, "_response"):
        dsgmr._response.cache_clear()  # the first call builds the map (once per grid and gains)
    first, _ = cpu_and_wall(run, 1)
    cpu, wall = cpu_and_wall(lambda: [run() for _ in range(20)], repeats)
    return {"first_call_cpu_s": first, "cpu_s": cpu / 20, "wall_s": wall / 20}


def _benchmark_gmm():
    from stiffflop_learning.gmm import GMM

    rng = np.random.default_rng(3)
    factors = rng.standard_normal((3, 6, 6))
    covariances = factors @ factors.transpose(0, 2, 1) / 6.0 + 0.3 * np.eye(6)
    return GMM.from_parameters(np.array([0.25, 0.45, 0.3]), rng.normal(size=(3, 6)), covariances)


def gmr_figures(repeats: int) -> dict:
    ours = importlib.import_module(
        "stiffflop_learning.gmr"
    )  # the module (stiffflop_learning.gmr is the function)

    gmm = _benchmark_gmm()
    x_in = np.random.default_rng(4).uniform(-2.0, 2.0, (N_QUERIES, 2))
    ins, outs = [0, 1], [2, 3, 4, 5]
    cpu, wall = cpu_and_wall(lambda: [ours.gmr(gmm, x_in, ins, outs) for _ in range(10)], repeats)
    out = {"queries": N_QUERIES, "with_covariances": {"cpu_s": cpu / 10, "wall_s": wall / 10}}
    if hasattr(ours, "condition"):
        conditional = ours.condition(gmm, ins, outs)
        for name, work in (("predict", conditional.predict), ("mean", conditional.mean)):
            cpu, wall = cpu_and_wall(lambda w=work: [w(x_in) for _ in range(10)], repeats)
            out[f"conditioned_{name}"] = {"cpu_s": cpu / 10, "wall_s": wall / 10}
    return out


def gmr_package_figures(repeats: int) -> dict | None:
    try:
        import gmr as package
    except ImportError:
        return None
    ours = importlib.import_module(
        "stiffflop_learning.gmr"
    )  # the module (stiffflop_learning.gmr is the function)

    gmm = _benchmark_gmm()
    x_in = np.random.default_rng(4).uniform(-2.0, 2.0, (N_QUERIES, 2))
    other = package.GMM(3, priors=gmm.priors, means=gmm.means, covariances=gmm.covariances)
    ins = np.array([0, 1])
    cpu, wall = cpu_and_wall(lambda: other.predict(ins, x_in), repeats)
    few = x_in[:PACKAGE_COV_QUERIES]
    per_query = [other.condition(ins, x).to_mvn() for x in few]
    cov_cpu, cov_wall = cpu_and_wall(lambda: [other.condition(ins, x).to_mvn() for x in few], 1)
    mean, cov = ours.gmr(gmm, x_in, [0, 1], [2, 3, 4, 5])
    return {
        "version": getattr(package, "__version__", None),
        "means": {"cpu_s": cpu, "wall_s": wall},
        "per_query_mean_and_covariance": {
            "queries": PACKAGE_COV_QUERIES,
            "cpu_s": cov_cpu,
            "wall_s": cov_wall,
            "cpu_s_per_2500": cov_cpu * N_QUERIES / PACKAGE_COV_QUERIES,
        },
        "max_abs_difference_means": float(np.abs(other.predict(ins, x_in) - mean).max()),
        "max_abs_difference_covariances": float(
            max(np.abs(mvn.covariance - c).max() for mvn, c in zip(per_query, cov, strict=False))
        ),
    }


def measure(n_rollouts: int, repeats: int, arrays_path: str | None) -> dict:
    figures, arrays = kinematic(n_rollouts, repeats)
    if arrays_path:
        np.savez(arrays_path, **arrays)
    return {
        "kinematic": figures,
        "kinematic_batched": kinematic_batched(n_rollouts, repeats),
        "dsgmr_integrate": dsgmr_integrate(repeats),
        "gmr": gmr_figures(repeats),
    }


def export_tree(revision: str, folder: pathlib.Path) -> str:
    """``stiffflop_learning`` and ``stiffflop_sim`` of ``revision`` under ``folder``; the full
    hash.  A revision from before the learning package was renamed has ``learning/``: it is
    extracted under the new name, its imports of ``learning`` renamed with it."""
    full = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", revision], check=True, capture_output=True, text=True
    ).stdout.strip()
    listed = subprocess.run(
        ["git", "-C", str(REPO), "ls-tree", "--name-only", full],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    learning = "stiffflop_learning" if "stiffflop_learning" in listed else "learning"
    archive = subprocess.run(
        ["git", "-C", str(REPO), "archive", full, learning, "stiffflop_sim"],
        check=True,
        capture_output=True,
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    if learning == "learning":
        (folder / "learning").rename(folder / "stiffflop_learning")
        for path in folder.rglob("*.py"):
            text = re.sub(
                r"(?m)^(\s*)from learning\b", r"\1from stiffflop_learning", path.read_text()
            )
            path.write_text(
                re.sub(r"(?m)^(\s*)import learning\b", r"\1import stiffflop_learning", text)
            )
    return full


def child(tree: pathlib.Path | None, args, arrays_path: str) -> dict:
    """``measure`` in a fresh process on ``tree`` (None: this checkout)."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    command = [sys.executable, __file__, "--child", "--arrays", arrays_path]
    command += ["--rollouts", str(args.rollouts), "--repeats", str(args.repeats)]
    done = subprocess.run(
        command, cwd=tree or REPO, env=env, check=True, capture_output=True, text=True
    )
    return json.loads(done.stdout)


def _leaves(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_leaves(value, f"{prefix}{key}."))
        elif isinstance(value, float):
            out[prefix + key] = value
    return out


def compare(args) -> dict:
    rounds = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as scratch:
        scratch = pathlib.Path(scratch)
        if args.baseline_tree:  # a prepared folder holding stiffflop_learning/ and stiffflop_sim/
            revision, tree = str(args.baseline_tree.resolve()), args.baseline_tree.resolve()
        else:
            revision, tree = export_tree(args.baseline, scratch), scratch
        for _ in range(args.rounds):
            rounds["before"].append(child(tree, args, str(scratch / "before.npz")))
            rounds["after"].append(child(None, args, str(scratch / "after.npz")))
        with np.load(scratch / "before.npz") as old, np.load(scratch / "after.npz") as new:
            differences = {f"max_abs_{k}": float(np.abs(old[k] - new[k]).max()) for k in old}
    medians = {}
    for side, runs in rounds.items():
        leaves = [_leaves({"r": run}) for run in runs]
        medians[side] = {k: statistics.median(x[k] for x in leaves) for k in leaves[0]}
    ratios = {
        k[2:]: medians["after"][k] / medians["before"][k]
        for k in medians["before"]
        if k in medians["after"] and medians["before"][k]
    }
    return {
        "baseline": revision,
        "rounds": rounds,
        "median_before": medians["before"],
        "median_after": medians["after"],
        "ratio_after_to_before": ratios,
        "differences_on_the_same_policies": differences,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=pathlib.Path, help="write the JSON here")
    parser.add_argument("--baseline", help="git revision to time before this tree")
    parser.add_argument(
        "--baseline-tree",
        type=pathlib.Path,
        help="or a folder with stiffflop_learning/ and stiffflop_sim/",
    )
    parser.add_argument("--rollouts", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--arrays", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.rollouts, args.repeats, args.arrays)))
        return 0
    report = {
        "command": " ".join(sys.argv),
        "threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        "load_average": os.getloadavg(),
        "this_tree": measure(args.rollouts, args.repeats, None),
        "gmr_package": gmr_package_figures(args.repeats),
    }
    if args.baseline or args.baseline_tree:
        report["comparison"] = compare(args)
    report["load_average_after"] = os.getloadavg()
    text = json.dumps(report, indent=2)
    if args.out:
        atomic_write_text(args.out, text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
