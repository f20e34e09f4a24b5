"""``stiffflop tip-errors``: the static and dynamic tip-error figures of the shipped arm
(``probes.tip_errors.tip_error_report``), as JSON and, with ``--out``, figures."""

from __future__ import annotations

import argparse
import json

from stiffflop_sim.atomic import atomic_write_json
from stiffflop_sim.cli.options import add_model, add_out, load_scene, positive
from stiffflop_sim.control import controller_for
from stiffflop_sim.output import out_folder

__all__ = ["add_arguments", "main"]

FIGURES = ("static_errors.png", "sweep_error.png", "sweep_paths.png")


def add_arguments(tip: argparse.ArgumentParser) -> None:
    """The options of ``stiffflop tip-errors``."""
    tip.add_argument(
        "--targets", type=positive(int), default=100, help="random feasible static targets"
    )
    tip.add_argument("--seed", type=int, default=0, help="seed of the random targets")
    tip.add_argument(
        "--hold", type=positive(float), default=2.0, help="seconds each static target is held"
    )
    add_model(tip)
    add_out(tip, "tip_errors.json and its figures; without it, printed only", required=False)


def main(args: argparse.Namespace) -> int:
    from stiffflop_sim.probes.tip_error_figures import write_tip_error_figures
    from stiffflop_sim.probes.tip_errors import tip_error_report

    out = out_folder(args.out, ["tip_errors.json", *FIGURES], args.force) if args.out else None
    model, path = load_scene(args.model)
    report, errors, sweep = tip_error_report(
        controller_for(model, path), n_targets=args.targets, seed=args.seed, hold=args.hold
    )
    print(json.dumps(report, indent=2))
    if out is not None:
        atomic_write_json(out / "tip_errors.json", report)
        written = write_tip_error_figures(out, errors, sweep)
        print(f"wrote {out / 'tip_errors.json'} and {', '.join(p.name for p in written)}")
    return 0
