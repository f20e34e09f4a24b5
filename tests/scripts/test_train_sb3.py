"""scripts/train_sb3.py without training: its one-line refusals (exit 2), the refusal of a
folder trained with other options, and a rerun that skips finished seeds and writes the
curve, its table and its figure from them (no Stable-Baselines3 needed)."""

import json

import pytest

pytest.importorskip("gymnasium")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--seeds", "0,x"], "--seeds '0,x'; allowed: integers in [0, 2**32), comma-separated"),
        (["--seeds", "1,1"], "--seeds '1,1'; allowed: each seed once"),
        (["--steps", "0"], "--steps '0'; allowed: an integer >= 1"),
        (["--steps", "10", "--eval-every", "20"], "--eval-every 20 is more than --steps 10"),
        (["--time-limit", "0"], "--time-limit 0.0; allowed: 0.01 to 60 s"),
        (["--reward", "sparse"], "argument --reward: invalid choice: 'sparse'"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, capsys, argv, message, load_script):
    with pytest.raises(SystemExit) as stop:
        load_script("train_sb3").main(["--out", str(tmp_path / "out"), *argv])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"train_sb3: error: {message}")


def _fake_seed(module, out, seed, options, mean):
    curve = [
        {"steps": n, "distances_mm": [mean * 2, mean * 2], "mean_mm": mean * 2} for n in (0,)
    ] + [{"steps": options["steps"], "distances_mm": [mean, mean], "mean_mm": mean}]
    blob = {
        "seed": seed,
        "options": options,
        "curve": curve,
        "final_distances_mm": [mean],
        "final_mean_mm": mean,
        "final_median_mm": mean,
        "wall_s": 1.0,
    }
    (out / f"seed{seed}.json").write_text(json.dumps(blob))


def test_a_rerun_skips_finished_seeds_and_refuses_other_options(tmp_path, capsys, load_script):
    module = load_script("train_sb3")
    out = tmp_path / "run"
    out.mkdir()
    options = {"steps": 100, "eval_every": 100, "time_limit": 0.05, "reward": "task", "algo": "ppo"}
    for seed, mean in ((0, 4.0), (1, 6.0)):
        _fake_seed(module, out, seed, options, mean)
    argv = ["--out", str(out), "--seeds", "0,1", "--steps", "100", "--eval-every", "100"]
    assert module.main([*argv, "--time-limit", "0.05"]) == 0
    printed = capsys.readouterr().out
    assert "seed 0: already in" in printed and "seed 1: already in" in printed
    curve = json.loads((out / "curve.json").read_text())
    assert [s["seed"] for s in curve["seeds"]] == [0, 1] and curve["do_nothing_mm"] > 1.0
    table = (out / "curve.md").read_text()
    assert "| 100 | 1 | 4.00 | 6.00 | 5.00 |" in table
    assert (out / "curve.png").read_bytes()[:4] == b"\x89PNG"
    for other in (["--time-limit", "0.5"], ["--time-limit", "0.05", "--algo", "sac"]):
        with pytest.raises(SystemExit) as stop:
            module.main([*argv, *other])
        assert stop.value.code == 2
        assert "was trained with" in capsys.readouterr().err
