"""Model stage: the MJCF of the arm, generated from ``params.RobotParams``.

- ``generator``: the ``MjSpec`` generator (modules as chains of short links, chambers as fixed
  tendons with lagged pressure actuators), the model folder's files, loading;
- ``actuators``: the jamming and tip-load actuators;
- ``scenes``: the shipped scenes (the arm alone, tissue), each one entry of ``SCENES``;
- ``resources``: where the shipped model folders live (package data, any install).

The names below are the stage's contract, imported here from the modules that define
them; ``actuators`` (the jamming and tip-load actuators the generator adds) is reached through
its module.

A newcomer opens ``generator`` first.
"""

from stiffflop_sim.model.generator import (
    arm_params,
    build_model,
    build_robot_spec,
    load_model,
    robot_xml,
    scene_path,
    write_model_files,
)
from stiffflop_sim.model.resources import (
    CALIBRATION_JSON,
    DEFAULT_MODULES,
    MODEL_DIR,
    ROBOT_XML,
    SCENE_XML,
    calibration_json,
    check_module_count,
    max_module_count,
    model_dir,
    model_folder_name,
    scene_xml,
    shipped_module_counts,
)
from stiffflop_sim.model.scenes import (
    SCENES,
    Scene,
    scene_text,
)

__all__ = [
    "CALIBRATION_JSON",
    "DEFAULT_MODULES",
    "MODEL_DIR",
    "ROBOT_XML",
    "SCENES",
    "SCENE_XML",
    "Scene",
    "arm_params",
    "build_model",
    "build_robot_spec",
    "calibration_json",
    "check_module_count",
    "load_model",
    "max_module_count",
    "model_dir",
    "model_folder_name",
    "robot_xml",
    "scene_path",
    "scene_text",
    "scene_xml",
    "shipped_module_counts",
    "write_model_files",
]
