"""The arm's envelope against the hardware's and the papers' box (issue 21, item 1).

Measures, on the physics (``stiffflop_sim.probes.envelope``): module 1's bend with one and with
two chambers at p_max and its elongation with all three, gravity off and hanging; and, from the
chamber map, the pressure-feasible (L, beta) region of every module over the learning papers'
box (L0 <= L <= 1.8 L0, beta <= 120 deg).  It also states the linear law's own bound: with
Hookean silicone the bend of one chamber over the elongation of all three is the cross-section
number d L0 A_m / (3 I), whatever the modulus and the pressure, so the hardware's 180 deg at
80 % asks that number to be at least pi / 0.8.

Usage: ``python scripts/envelope_study.py [--model DIR_OR_SCENE] [--out DIR]``.  Writes
``envelope.json`` and ``envelope.png`` into ``--out`` (default ``docs/``); deterministic.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stiffflop_sim.atomic import atomic_write_json  # noqa: E402
from stiffflop_sim.cli.options import load_scene  # noqa: E402
from stiffflop_sim.control import controller_for  # noqa: E402
from stiffflop_sim.errors import UserInputError  # noqa: E402
from stiffflop_sim.params import DEFAULT  # noqa: E402
from stiffflop_sim.physics.model_folder import ModelFolder  # noqa: E402
from stiffflop_sim.probes.envelope import feasible_region, measure_envelope  # noqa: E402

HARDWARE_BEND = math.pi  # rad per module, one chamber: Bruno et al., ICRA 2014 ("about 180 deg")
HARDWARE_ELONGATION = 0.8  # all three chambers: the same prototype ("about 80 %")
PAPER_MAX_BETA = 2.0 * math.pi / 3.0  # the learning papers' box (Malekzadeh et al. 2014)
PAPER_MAX_ELONGATION = 0.8


def linear_bound(params) -> dict:
    """The Hookean chain's bend per elongation, d L0 A_m / (3 I), and what the hardware asks."""
    module = params.module
    ratio = (
        module.chamber_offset * module.rest_length * module.matrix_area / (3 * module.second_moment)
    )
    return {
        "bend_per_elongation": ratio,
        "hardware_asks": HARDWARE_BEND / HARDWARE_ELONGATION,
        "bend_at_hardware_elongation_deg": math.degrees(ratio * HARDWARE_ELONGATION),
    }


def cross_section_sweep(params) -> dict:
    """The largest d L0 A_m / (3 I) over circular three-bore sections with 1 mm walls: bore
    radius 2-8 mm, channel radius 2-4.5 mm, every offset the walls allow, for the 30 and 40 mm
    modules; overall, and among the sections whose three chambers reach the hardware's 80 %
    elongation at this arm's p_max and modulus (the linear law's eps_3 = 3 A p / (E A_m))."""
    module, material = params.module, params.material
    out = {}
    for diameter_mm in (30, 40):
        radius = diameter_mm / 2000.0
        best = {"any": (0.0, None), "elongating_80_percent": (0.0, None)}
        for channel in (0.002, 0.003, 0.0045):
            for bore in np.linspace(0.002, 0.008, 25):
                for offset in np.linspace(channel + bore + 0.001, radius - bore - 0.001, 25):
                    section = dataclasses.replace(
                        module,
                        outer_radius=radius,
                        channel_radius=channel,
                        chamber_bore_radius=float(bore),
                        chamber_offset=float(offset),
                    )
                    try:
                        section.validate()
                    except UserInputError:
                        continue
                    ratio = linear_bound(params.replace(module=section))["bend_per_elongation"]
                    push = 3 * section.chamber_area * module.max_pressure
                    elongation = push / (material.youngs_modulus * section.matrix_area)
                    shape = {"channel_m": channel, "bore_m": float(bore), "offset_m": float(offset)}
                    for name, ok in (("any", True), ("elongating_80_percent", elongation >= 0.8)):
                        if ok and ratio > best[name][0]:
                            best[name] = (ratio, shape)
        out[f"{diameter_mm}_mm"] = {
            name: {"bend_per_elongation": r, "section": shape} for name, (r, shape) in best.items()
        }
    return out


def figure(path: Path, betas: np.ndarray, region: np.ndarray, rest: np.ndarray, bends) -> None:
    fig, ax = plt.subplots(figsize=(7.2, 5.6), dpi=110)
    ax.add_patch(
        plt.Rectangle(
            (1.0, 0.0),
            PAPER_MAX_ELONGATION,
            math.degrees(PAPER_MAX_BETA),
            fill=False,
            lw=1.5,
            ls="--",
            color="0.3",
            label="papers' box (L0 <= L <= 1.8 L0, beta <= 120 deg)",
        )
    )
    colours = ("tab:blue", "tab:orange", "tab:green")
    for i in range(region.shape[1]):
        lo, hi = region[:, i, 0] / rest[i], region[:, i, 1] / rest[i]
        ok = np.isfinite(lo)
        deg = np.degrees(betas)
        ax.fill_betweenx(
            deg[ok],
            lo[ok],
            hi[ok],
            color=colours[i % 3],
            alpha=0.25 if i else 0.35,
            label=f"module {i + 1}: every direction in the pressure band",
        )
    one = bends["one_chamber_at_p_max"][0]
    ax.plot(1 + one["elongation"], one["bend_deg"], "ko", label="one chamber at p_max (physics)")
    ax.axhline(
        math.degrees(HARDWARE_BEND),
        color="tab:red",
        lw=1.0,
        label="hardware: one chamber bends a module ~180 deg (Bruno et al. 2014)",
    )
    ax.set_xlabel("module length L / L0")
    ax.set_ylabel("bend beta (deg)")
    ax.set_xlim(0.95, 1.9)
    ax.set_ylim(0, 190)
    ax.set_title("Pressure-feasible (L, beta) per module, gravity aside")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="a model folder or scene file")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="output folder")
    args = parser.parse_args(argv)
    try:
        model, path = load_scene(args.model)
        folder = ModelFolder.of_scene(path)
        params = DEFAULT if folder is None else folder.params
    except UserInputError as exc:
        print(f"envelope_study: error: {exc}", file=sys.stderr)
        return 2
    controller = controller_for(model, path)
    betas = np.radians(np.arange(0.0, 181.0, 2.0))
    region = feasible_region(controller, betas)
    off = measure_envelope(model, gravity=False).summary()
    on = measure_envelope(model, gravity=True).summary()
    rest = controller.layout.rest_length
    inside = np.isfinite(region[:, :, 0]).all(axis=1)
    largest = float(np.degrees(betas[inside].max())) if inside.any() else 0.0
    report = {
        "model_file": str(path),
        "gravity_off": off,
        "hanging": on,
        "largest_bend_held_in_every_direction_deg": largest,
        "papers_box_beta_reached": largest >= math.degrees(PAPER_MAX_BETA),
        "linear_bound": linear_bound(params),
        "cross_section_sweep": cross_section_sweep(params),
        "feasible_region": [
            {"beta_deg": float(np.degrees(b)), "length_over_L0": (r / rest[:, None]).tolist()}
            for b, r in zip(betas, np.where(np.isfinite(region), region, np.nan), strict=True)
            if np.isfinite(r).all()
        ],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.out / "envelope.json", report)
    figure(args.out / "envelope.png", betas, region, rest, off)
    print(json.dumps({k: v for k, v in report.items() if k != "feasible_region"}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
