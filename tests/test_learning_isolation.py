"""The numerical core of learning/ must not import mujoco (STYLE.md, point 3)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ALLOWED_PREFIXES = ("physics", "rollout")  # modules that wire learning to MuJoCo rollouts


def core_modules() -> list[str]:
    """Every module under learning/ except physics*.py and rollout*.py."""
    names = sorted(path.stem for path in (ROOT / "learning").glob("*.py"))
    return [
        f"learning.{name}"
        for name in names
        if name != "__init__" and not name.startswith(ALLOWED_PREFIXES)
    ]


def test_core_modules_are_found():
    modules = core_modules()
    assert {"learning.octopus", "learning.retarget", "learning.surfaces"} <= set(modules)


def test_learning_core_does_not_import_mujoco():
    imports = ", ".join(["learning", *core_modules()])
    code = f"import sys, {imports}\nassert 'mujoco' not in sys.modules, 'mujoco was imported'"
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr[-2000:]
