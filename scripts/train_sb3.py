"""A trained baseline on StiffFlop/Reach-v0: PPO or SAC (Stable-Baselines3) over several seeds.

Per seed: the agent (``--algo``) learns on ``StiffFlop/Reach-v0`` (normalised actions, the
observation rescaled from its finite bounds to [-1, 1]); every ``--eval-every`` environment
steps the deterministic policy runs ``EVAL_EPISODES`` fixed evaluation episodes (their own
seeds, the same for every seed and point) and the mean final tip distance |tip - target| at
the episode's last step is recorded; at the end ``FINAL_EPISODES`` fixed episodes give the
trained policy's tip error.

Writes under ``--out``: ``seed{S}.json`` (that seed's curve, final errors, wall time) and
``seed{S}_policy.zip`` when the seed finishes, both atomically; then ``curve.json`` (every
seed, the options, the do-nothing reference), ``curve.png`` and ``curve.md`` (the table).
A rerun with the same options skips the seeds already written (an interrupted run resumes
seed by seed); other options on a folder that has results are refused.

Usage: .venv/bin/python scripts/train_sb3.py --out results/sb3 [--seeds 0,1,2]
       [--steps 25000] [--eval-every 2500] [--time-limit 1.0] [--workers 1]
       [--reward task|distance] [--algo ppo|sac]
Needs the ``rl`` extra (``pip install .[rl]``: Stable-Baselines3 and Gymnasium).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import io
import json
import multiprocessing
import pathlib
import sys
import time

import numpy as np

from stiffflop_sim.atomic import atomic_write, atomic_write_json, atomic_write_text

ENV_ID = "StiffFlop/Reach-v0"
# s per episode.  The registered default is 5 s (500 steps); a held pressure command brings
# the tip within 1 mm of where it settles in 0.24-0.64 s (4 random commands, measured), so
# 1 s episodes measure the settled tip and give a step budget five times as many targets
TIME_LIMIT = 1.0
EVAL_EPISODES = 5  # per curve point: a few fixed targets (the brief), 100 steps each at 1 s
FINAL_EPISODES = 20  # the trained policy's tip error: more targets, once per seed
EVAL_SEED = 10_000  # evaluation episode i resets with seed EVAL_SEED + i: none a training seed
# SAC's hyper-parameters: SB3's defaults except the two below.  Two layers of 64: at 2 shared
# cores a step with its gradient update took 22 ms against 42 ms with the default 256 (measured,
# 600 steps each), so twice the steps fit the same wall time.  learning_starts: 1000 random
# steps (10 episodes of 1 s) fill the buffer first.
NET_ARCH = (64, 64)
LEARNING_STARTS = 1000
# what SAC learns from (--reward): the task's own reward (Gaussian: 1 within 2 mm, 0.1 at 22 mm,
# 0.002 at the 33 mm a hanging arm typically misses by, so nearly sparse from home), or the dense
# -|tip - target| / TARGET_MARGIN (-1 at 20 mm).  The evaluation measures the tip distance alike.
REWARDS = ("task", "distance")
# the learner (--algo).  SAC (SB3's defaults but the two above) did not learn in 25,000 steps
# on either reward (docs/rl.md).  PPO: SB3's defaults (2048 steps per update, 10 epochs of
# minibatches of 64, clip 0.2) with the same 64 x 64 networks and a discount of 0.98, a horizon
# of ~50 steps (0.5 s) for 100-step episodes: the arm settles in 0.24-0.64 s
ALGORITHMS = ("ppo", "sac")
PPO_GAMMA = 0.98
SEED_LIMIT = 2**32  # numpy and Gymnasium take seeds in [0, 2**32)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse prints usage first)
        self.exit(2, f"train_sb3: error: {message}\n")


def _fail(message: str):
    sys.stderr.write(f"train_sb3: error: {message}\n")
    sys.exit(2)


def parse(argv) -> argparse.Namespace:
    parser = _Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--steps", default="25000", help="environment steps per seed")
    parser.add_argument("--eval-every", default="2500", help="environment steps between points")
    parser.add_argument("--time-limit", default=str(TIME_LIMIT), help="s per episode")
    parser.add_argument("--workers", default="1", help="seeds trained at once (processes)")
    parser.add_argument(
        "--reward",
        choices=REWARDS,
        default="task",
        help="what the agent learns from: the task's reward or -|tip - target| / 20 mm",
    )
    parser.add_argument("--algo", choices=ALGORITHMS, default="ppo", help="the learner")
    args = parser.parse_args(argv)
    text = args.seeds
    parts = [part.strip() for part in text.split(",")]
    args.seeds = [int(part) for part in parts if part.isdigit()]
    if len(args.seeds) != len(parts) or any(s >= SEED_LIMIT for s in args.seeds):
        _fail(f"--seeds {text!r}; allowed: integers in [0, 2**32), comma-separated")
    if len(set(args.seeds)) != len(args.seeds):
        _fail(f"--seeds {text!r}; allowed: each seed once")
    for name, low in (("steps", 1), ("eval_every", 1), ("workers", 1)):
        text = getattr(args, name)
        value = int(text) if text.isdigit() else 0
        if value < low:
            _fail(f"--{name.replace('_', '-')} {text!r}; allowed: an integer >= {low}")
        setattr(args, name, value)
    if args.eval_every > args.steps:
        _fail(f"--eval-every {args.eval_every} is more than --steps {args.steps}")
    try:
        args.time_limit = float(args.time_limit)
    except ValueError:
        args.time_limit = float("nan")
    if not (np.isfinite(args.time_limit) and 0.01 <= args.time_limit <= 60):
        _fail(f"--time-limit {args.time_limit}; allowed: 0.01 to 60 s (at least one 10 ms step)")
    if args.out.exists() and not args.out.is_dir():
        _fail(f"--out {args.out} is a file; allowed: a folder (new, or one this script wrote)")
    return args


def make_env(time_limit: float, reward: str = "task"):
    """The environment SAC sees: observations rescaled to [-1, 1] (their bounds are finite,
    ``stiffflop_sim.rl.bounds``: one scale for every entry); ``reward="distance"``: the
    dense -|tip - target| / ``TARGET_MARGIN`` per step instead of the task's reward."""
    import gymnasium

    import stiffflop_sim.rl.gym_envs  # noqa: F401  (registers StiffFlop/*)
    from stiffflop_sim.rl import suite

    class DistanceReward(gymnasium.Wrapper):
        def step(self, action):
            observation, _, terminated, truncated, info = self.env.step(action)
            distance = self.env.unwrapped.dm_env.physics.tip_to_target_distance()
            return observation, -distance / suite.TARGET_MARGIN, terminated, truncated, info

    env = gymnasium.make(ENV_ID, time_limit=time_limit)
    if reward == "distance":
        env = DistanceReward(env)
    return gymnasium.wrappers.RescaleObservation(env, -1.0, 1.0)


def final_distances(env, act, episodes: int) -> list[float]:
    """|tip - target| (m) at the last step of the fixed evaluation episodes, acting with
    ``act(observation) -> action``."""
    distances = []
    for i in range(episodes):
        observation, _ = env.reset(seed=EVAL_SEED + i)
        ended = False
        while not ended:
            observation, _, terminated, truncated, _ = env.step(act(observation))
            ended = terminated or truncated
        distances.append(env.unwrapped.dm_env.physics.tip_to_target_distance())
    return distances


def train_seed(seed: int, options: dict, out: pathlib.Path) -> dict:
    """Train and evaluate one seed; write its JSON and policy; return the JSON's content."""
    import torch
    from stable_baselines3 import PPO, SAC

    torch.set_num_threads(1)  # one core per seed: the workers share the machine
    started = time.perf_counter()
    env = make_env(options["time_limit"], options["reward"])
    evaluation = make_env(options["time_limit"])  # measures the tip distance, whatever the reward
    common = {"seed": seed, "policy_kwargs": {"net_arch": list(NET_ARCH)}, "verbose": 0}
    if options.get("algo", "sac") == "ppo":  # a seed file without "algo" was trained by SAC
        model = PPO("MlpPolicy", env, gamma=PPO_GAMMA, **common)
    else:
        model = SAC("MlpPolicy", env, learning_starts=LEARNING_STARTS, **common)

    def act(observation):
        return model.predict(observation, deterministic=True)[0]

    curve = [
        {
            "steps": 0,
            "distances_mm": [1e3 * d for d in final_distances(evaluation, act, EVAL_EPISODES)],
        }
    ]
    while curve[-1]["steps"] < options["steps"]:
        chunk = min(options["eval_every"], options["steps"] - curve[-1]["steps"])
        model.learn(chunk, reset_num_timesteps=False)
        distances = final_distances(evaluation, act, EVAL_EPISODES)
        curve.append(
            {"steps": int(model.num_timesteps), "distances_mm": [1e3 * d for d in distances]}
        )
        mean = float(np.mean(distances)) * 1e3
        print(
            f"seed {seed}: {model.num_timesteps} steps, mean final tip distance {mean:.2f} mm",
            flush=True,
        )
    for point in curve:
        point["mean_mm"] = float(np.mean(point["distances_mm"]))
    final = [1e3 * d for d in final_distances(evaluation, act, FINAL_EPISODES)]
    result = {
        "seed": seed,
        "options": options,
        "curve": curve,
        "final_distances_mm": final,
        "final_mean_mm": float(np.mean(final)),
        "final_median_mm": float(np.median(final)),
        "wall_s": time.perf_counter() - started,
    }

    def save(tmp: str) -> None:
        buffer = io.BytesIO()
        model.save(buffer)
        pathlib.Path(tmp).write_bytes(buffer.getvalue())

    atomic_write(out / f"seed{seed}_policy.zip", save)
    atomic_write_json(out / f"seed{seed}.json", result)  # last: its presence marks the seed done
    return result


def do_nothing_mm(time_limit: float) -> float:
    """The reference: all chambers at 0 Pa (action -1), the arm hanging at home."""
    env = make_env(time_limit)
    return 1e3 * float(
        np.mean(
            final_distances(
                env, lambda _: -np.ones(env.action_space.shape, np.float32), EVAL_EPISODES
            )
        )
    )


def table(results: list[dict]) -> str:
    steps = [point["steps"] for point in results[0]["curve"]]
    head = "| steps | simulated s | " + " | ".join(f"seed {r['seed']} (mm)" for r in results)
    lines = [head + " | mean (mm) |", "|" + " --- |" * (len(results) + 3)]
    for i, n in enumerate(steps):
        means = [r["curve"][i]["mean_mm"] for r in results]
        cells = " | ".join(f"{m:.2f}" for m in means)
        lines.append(f"| {n} | {n * 0.01:.0f} | {cells} | {np.mean(means):.2f} |")
    finals = " | ".join(
        f"{r['final_mean_mm']:.2f} (median {r['final_median_mm']:.2f})" for r in results
    )
    overall = np.mean([r["final_mean_mm"] for r in results])
    lines.append(f"| trained, {FINAL_EPISODES} episodes | | {finals} | {overall:.2f} |")
    return "\n".join(lines) + "\n"


def plot(results: list[dict], reference_mm: float, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.6), dpi=100)
    steps = np.array([point["steps"] for point in results[0]["curve"]])
    means = np.array([[point["mean_mm"] for point in r["curve"]] for r in results])
    for r, row in zip(results, means, strict=True):
        ax.plot(steps, row, lw=1, alpha=0.6, label=f"seed {r['seed']}")
    ax.plot(steps, means.mean(axis=0), color="k", lw=2, label="mean over seeds")
    ax.axhline(reference_mm, color="grey", ls="--", lw=1, label="do nothing (0 Pa)")
    ax.set_xlabel("environment steps (10 ms each)")
    ax.set_ylabel(f"mean final tip distance (mm, {EVAL_EPISODES} episodes)")
    ax.set_yscale("log")
    algo = results[0]["options"].get("algo", "sac").upper()
    ax.set_title(f"{algo} on {ENV_ID}, learning from the {results[0]['options']['reward']} reward")
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)


def main(argv=None) -> int:
    args = parse(argv)
    options = {
        "steps": args.steps,
        "eval_every": args.eval_every,
        "time_limit": args.time_limit,
        "reward": args.reward,
        "algo": args.algo,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    done = {}
    for seed in args.seeds:
        path = args.out / f"seed{seed}.json"
        if path.is_file():
            written = json.loads(path.read_text())
            if written["options"] != options:
                _fail(
                    f"{path} was trained with {written['options']}, not {options}; allowed: "
                    "the same options, or another --out"
                )
            done[seed] = written
            print(f"seed {seed}: already in {path}, skipped", flush=True)
    todo = [seed for seed in args.seeds if seed not in done]
    try:
        context = multiprocessing.get_context("spawn")  # torch and MuJoCo: no fork
        with concurrent.futures.ProcessPoolExecutor(
            min(args.workers, max(len(todo), 1)), mp_context=context
        ) as pool:
            futures = {pool.submit(train_seed, seed, options, args.out): seed for seed in todo}
            for future in concurrent.futures.as_completed(futures):
                result = future.result()
                done[result["seed"]] = result
                print(
                    f"seed {result['seed']}: final tip distance {result['final_mean_mm']:.2f} mm "
                    f"(median {result['final_median_mm']:.2f}), {result['wall_s']:.0f} s",
                    flush=True,
                )
    except KeyboardInterrupt:
        finished = sorted(done)
        sys.stderr.write(
            f"train_sb3: interrupted; finished seeds {finished} are in {args.out}; run the same "
            "command again to train the others\n"
        )
        return 130
    results = [done[seed] for seed in args.seeds]
    reference = do_nothing_mm(args.time_limit)
    atomic_write_json(
        args.out / "curve.json",
        {"env": ENV_ID, "options": options, "do_nothing_mm": reference, "seeds": results},
    )
    atomic_write_text(args.out / "curve.md", table(results))
    plot(results, reference, args.out / "curve.png")
    print(table(results), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
