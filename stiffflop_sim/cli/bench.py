"""``stiffflop bench``: the controlled loop's throughput against bare ``mj_step``."""

from __future__ import annotations

import argparse
import json

from stiffflop_sim.atomic import atomic_write_json
from stiffflop_sim.cli.options import add_model, add_out, load_scene, positive
from stiffflop_sim.control import controller_for
from stiffflop_sim.output import out_folder

__all__ = ["add_arguments", "main"]


def add_arguments(bench: argparse.ArgumentParser) -> None:
    """The options of ``stiffflop bench``."""
    bench.add_argument(
        "--seconds", type=positive(float), default=3.0, help="simulated seconds per timing"
    )
    bench.add_argument(
        "--repeats", type=positive(int), default=3, help="timings per case (the best counts)"
    )
    add_model(bench)
    add_out(bench, "bench.json; without it, printed only", required=False)


def main(args: argparse.Namespace) -> int:
    from stiffflop_sim.probes import bench

    out = out_folder(args.out, ["bench.json"], args.force) if args.out else None
    model, path = load_scene(args.model)
    report = bench.run_benchmark(
        model,
        seconds=args.seconds,
        repeats=args.repeats,
        controller=controller_for(model, path),
    )
    report.pop("samples")
    print(json.dumps(report, indent=2))
    if out is not None:
        atomic_write_json(out / "bench.json", report)
        print(f"wrote {out / 'bench.json'}")
    return 0
