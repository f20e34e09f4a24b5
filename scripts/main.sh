#!/usr/bin/env bash
# Set up (if needed) and run the main job: the paper's experiment end to end
# (octopus reach -> DS-GMR -> retargeting -> RWR self-refinement on physics rollouts),
# writing its report, figures and video to results/reproduce (override: OUT=dir).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
OUT="${OUT:-results/reproduce}"
if .venv/bin/stiffflop reproduce --help >/dev/null 2>&1; then
  exec .venv/bin/stiffflop reproduce --out "$OUT" --resume "$@"
else
  # before the learning pipeline is installed: a headless run with its video
  exec .venv/bin/stiffflop simulate --demo sweep --settle 1 --out "$OUT" --video "$@"
fi
