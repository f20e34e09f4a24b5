"""dm_control-style suite: the registry and load, the reach task (dm_env conformance,
determinism, read-outs, actions, stiffness actions) and the press task (conformance,
determinism, the force reward, a controlled press, the holdable-force limit)."""

import dm_env
import mujoco
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.errors import UserInputError
from stiffflop_sim.kinematics import cc as kinematics
from stiffflop_sim.model import resources
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics.layout import ArmLayout, model_fingerprint
from stiffflop_sim.rl import suite
from stiffflop_sim.run.trajectory import PRESS_DEPTH


def random_actions(env, n, seed=0):
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    return rng.uniform(spec.minimum, spec.maximum, size=(n,) + spec.shape)


def rollout(env, actions):
    steps = [env.reset()]
    for action in actions:
        steps.append(env.step(action))
    return steps


def assert_identical_rollouts(first_run, second_run):
    """Every observation bit for bit, every reward exactly."""
    for first, second in zip(first_run, second_run, strict=True):
        for name in first.observation:
            np.testing.assert_array_equal(first.observation[name], second.observation[name])
        assert first.reward == second.reward


def test_episode_conforms_to_dm_env_specs():
    env = suite.reach(time_limit=0.1, random=0)  # 10 agent steps of 10 ms
    obs_spec, action_spec = env.observation_spec(), env.action_spec()
    assert action_spec.shape == (6,)
    assert np.all(action_spec.minimum == 0.0) and np.all(action_spec.maximum == 200e3)
    assert action_spec.name.split("\t")[0] == "m1_chamber0"
    steps = rollout(env, random_actions(env, 10))
    assert [s.step_type for s in steps] == (
        [dm_env.StepType.FIRST] + [dm_env.StepType.MID] * 9 + [dm_env.StepType.LAST]
    )
    for step in steps:
        assert set(step.observation) == set(obs_spec)
        for name, value in step.observation.items():
            obs_spec[name].validate(value)  # shape and dtype
            assert np.isfinite(value).all(), name
        assert np.all(
            (0.0 <= step.observation["pressures"]) & (step.observation["pressures"] <= 1.0)
        )
    for step in steps[1:]:
        assert 0.0 <= step.reward <= 1.0 and step.discount == 1.0
    assert env.physics.data.time == pytest.approx(0.1)
    assert env.step(random_actions(env, 1)[0]).first()  # a step after LAST resets


def test_one_agent_step_is_a_whole_number_of_physics_steps():
    env = suite.reach(random=0)
    env.reset()
    env.step(np.zeros(6))
    assert env.physics.data.time == pytest.approx(suite.CONTROL_TIMESTEP)
    steps = suite.CONTROL_TIMESTEP / env.physics.timestep()
    assert steps == pytest.approx(round(steps)) and round(steps) == 8  # 10 ms of 1.25 ms


def test_same_seed_gives_an_identical_trajectory_and_other_seeds_other_targets():
    actions = random_actions(suite.reach(random=0), 15, seed=4)
    runs = [rollout(suite.reach(time_limit=0.5, random=seed), actions) for seed in (7, 7, 8)]
    assert_identical_rollouts(runs[0], runs[1])
    targets = [run[0].observation["target"] for run in runs]
    assert np.linalg.norm(targets[0] - targets[2]) > 1e-3
    env = suite.reach(random=7)  # consecutive episodes draw new targets
    assert not np.array_equal(env.reset().observation["target"], env.reset().observation["target"])


def test_physics_readouts_agree_with_arm_layout_on_the_raw_structs():
    env = suite.reach(random=1)
    env.reset()
    for action in random_actions(env, 5, seed=2):
        env.step(action)
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    layout = ArmLayout(model)
    np.testing.assert_array_equal(physics.tip_position(), layout.tip_position(data))
    np.testing.assert_array_equal(physics.module_states(), layout.module_states(data))
    pressures = layout.pressures_from_ctrl(data.ctrl)
    np.testing.assert_array_equal(physics.chamber_pressures(), pressures)
    np.testing.assert_allclose(physics.chamber_pressures().ravel(), action)
    # the model's own sensors (frame of m2_tip relative to the base site) agree
    np.testing.assert_allclose(
        physics.tip_position(), physics.named.data.sensordata["m2_tip_pos"], atol=1e-12
    )
    position, rotation = physics.tip_pose()
    np.testing.assert_array_equal(position, physics.tip_position())
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    origin, base_rot = layout.base_frame(data)
    world_tip_rot = data.site_xmat[layout.tip_site].reshape(3, 3)
    np.testing.assert_allclose(base_rot @ rotation, world_tip_rot, atol=1e-12)
    mocap_world = data.xpos[model.body("tip_target").id]
    np.testing.assert_allclose(
        physics.target_position(), base_rot.T @ (mocap_world - origin), atol=1e-12
    )
    np.testing.assert_allclose(
        physics.tip_to_target(), physics.target_position() - physics.tip_position()
    )


def test_sampled_targets_lie_in_the_workspace_and_are_the_cc_tip():
    env = suite.reach()
    controller = CCController(env.physics.model.ptr)
    random = np.random.RandomState(5)
    rest = controller.map.rest_length
    for _ in range(20):
        cc, tip = suite.sample_target(controller, random)
        assert np.all((cc[:, 0] >= rest) & (cc[:, 0] <= 1.8 * rest))
        assert np.all((cc[:, 2] >= 0) & (cc[:, 2] <= kinematics.MAX_BETA))
        np.testing.assert_allclose(tip, kinematics.tip_pose(cc)[0])
        assert controller.make_feasible(cc[None])[1] == 0  # the controller agrees


def test_reward_is_one_at_the_target_and_a_tenth_at_the_margin():
    env = suite.reach(random=0)
    env.reset()
    physics, task = env.physics, env.task
    tip = physics.tip_position()
    physics.set_target_position(tip)
    assert task.get_reward(physics) == 1.0
    offset = suite.TARGET_TOLERANCE + suite.TARGET_MARGIN
    physics.set_target_position(tip + np.array([0.0, offset, 0.0]))
    assert task.get_reward(physics) == pytest.approx(0.1)
    physics.set_target_position(tip + np.array([0.0, 0.0, 0.2]))
    assert task.get_reward(physics) < 1e-6


def test_actions_outside_the_bounds_are_clipped_to_them():
    p_max = 200e3
    wild = np.array([-5e4, 2.5 * p_max, 0.5 * p_max, 1e9, -1.0, 0.25 * p_max])
    clipped = np.clip(wild, 0.0, p_max)
    runs = [rollout(suite.reach(random=3), [action] * 3) for action in (wild, clipped)]
    assert_identical_rollouts(*runs)
    np.testing.assert_allclose(runs[0][-1].observation["pressures"], clipped / p_max)


def test_malformed_actions_are_value_errors():
    env = suite.reach(random=0)
    env.reset()
    with pytest.raises(ValueError, match=r"shape \(5,\); expected \(6,\)"):
        env.step(np.zeros(5))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0]))


class TestReachConformsToDmEnv(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own conformance checks (reset, step, spec validity, episode restarts)."""

    def make_object_under_test(self):
        return suite.reach(time_limit=0.1, random=0)


def test_the_suite_registers_reach_by_name_and_tag():
    assert suite.ALL_TASKS == ("reach", "press")
    assert suite.BENCHMARKING == ("reach",)
    assert suite.SUITE["reach"] is suite.reach
    assert suite.SUITE["press"] is suite.press
    assert set(suite.SUITE.tagged("benchmarking")) == {"reach"}


def test_load_builds_the_same_environment_as_the_factory():
    by_name = suite.load("reach", task_kwargs={"time_limit": 0.05, "random": 3})
    direct = suite.reach(time_limit=0.05, random=3)
    first, second = by_name.reset(), direct.reset()
    np.testing.assert_array_equal(first.observation["target"], second.observation["target"])
    steps = rollout(by_name, np.zeros((5, 6)))
    assert steps[-1].last() and by_name.physics.data.time == pytest.approx(0.05)


def test_load_passes_environment_kwargs_to_the_environment():
    env = suite.load("reach", environment_kwargs={"flat_observation": True})
    assert list(env.observation_spec()) == ["observations"]
    assert env.reset().observation["observations"].shape == (6 + 3 + 3 + 6,)


def test_load_refuses_an_unknown_task_or_task_option_naming_what_is_allowed():
    with pytest.raises(UserInputError, match=r"task_name='swim' .* allowed: reach, press$"):
        suite.load("swim")
    with pytest.raises(UserInputError, match=r"task_name=None"):
        suite.load(None)
    with pytest.raises(
        UserInputError,
        match=r"\['seed'\] .* allowed: time_limit, random, stiffness_actions, model$",
    ):
        suite.load("reach", task_kwargs={"seed": 0})
    with pytest.raises(UserInputError, match=r"\['force'\] .* allowed: .*target_force"):
        suite.load("press", task_kwargs={"force": 1.0})


def test_the_model_comes_from_the_package_whatever_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    xml, assets = suite.get_model_and_assets()
    assert set(assets) == {"stiffflop.xml"}
    from_string = mujoco.MjModel.from_xml_string(xml, assets)
    from_file = mujoco.MjModel.from_xml_path(str(resources.SCENE_XML))
    assert model_fingerprint(from_string) == model_fingerprint(from_file)
    # 3 joints (slide, 2 hinges) per link
    assert from_string.nq == from_file.nq == 3 * DEFAULT.sim.segments_per_module * DEFAULT.n_modules


# ---- stiffness actions ------------------------------------------------------------------


def test_stiffness_actions_extend_the_action_spec_by_one_input_per_module():
    env = suite.reach(random=0, stiffness_actions=True)
    spec = env.action_spec()
    assert spec.shape == (8,)
    np.testing.assert_array_equal(spec.minimum, np.zeros(8))
    np.testing.assert_array_equal(spec.maximum, [200e3] * 6 + [1.0, 1.0])
    assert spec.name.split("\t")[-2:] == ["m1_stiffness", "m2_stiffness"]
    assert env.observation_spec()["stiffness"].shape == (2,)
    assert "stiffness" not in suite.reach(random=0).observation_spec()


def test_a_stiffness_action_jams_its_module_around_the_shape_it_held():
    env = suite.reach(random=0, stiffness_actions=True)
    env.reset()
    physics = env.physics
    layout = physics.layout
    pressures = np.full(6, 20e3)
    for _ in range(3):
        env.step(np.concatenate([pressures, [0.0, 0.0]]))
    held = physics.data.qpos[layout.jam_qpos[0]].copy()  # m1's joints when v rises from 0
    step = env.step(np.concatenate([pressures, [0.5, 0.0]]))
    ratio = DEFAULT.jamming.stiffness_ratio(0.5)  # 1 + (3 - 1) 0.5 = 2
    ctrl = physics.data.ctrl
    np.testing.assert_array_equal(ctrl[layout.jam_gain[0]], ratio - 1.0)
    np.testing.assert_allclose(ctrl[layout.jam_hold[0]], (ratio - 1.0) * held, rtol=1e-12)
    assert np.all(ctrl[layout.jam_gain[1]] == 0) and np.all(ctrl[layout.jam_hold[1]] == 0)
    np.testing.assert_array_equal(step.observation["stiffness"], [0.5, 0.0])
    env.step(np.concatenate([pressures, [1.0, 0.0]]))  # still locked at the same shape
    np.testing.assert_allclose(ctrl[layout.jam_hold[0]], 2.0 * held, rtol=1e-12)
    env.step(np.concatenate([pressures, [0.0, 0.0]]))  # released
    assert np.all(ctrl[layout.jam_gain] == 0) and np.all(ctrl[layout.jam_hold] == 0)


def test_a_jammed_module_bends_less_under_the_same_chamber_pressure():
    bends = []
    for v in (0.0, 1.0):
        env = suite.reach(random=0, stiffness_actions=True)
        env.reset()
        action = np.zeros(8)
        action[6] = v  # lock m1 straight, at rest
        env.step(action)
        action[0] = 60e3  # then inflate m1_chamber0
        for _ in range(30):  # 0.3 s: the unjammed module is near its static bend
            env.step(action)
        bends.append(env.physics.module_states()[0, 2])
    # k(1) = 3: the locked module takes about a third of the bend
    assert bends[0] > 0.1
    assert bends[1] < 0.5 * bends[0]


def test_bad_stiffness_options_and_actions_are_refused_in_one_line():
    with pytest.raises(UserInputError, match=r"^stiffness_actions='yes'; allowed: True or False$"):
        suite.reach(stiffness_actions="yes")
    env = suite.reach(random=0, stiffness_actions=True)
    env.reset()
    with pytest.raises(UserInputError, match=r"shape \(6,\); expected \(8,\).*stiffness inputs"):
        env.step(np.zeros(6))


class TestReachWithStiffnessActionsConformsToDmEnv(
    test_utils.EnvironmentTestMixin, absltest.TestCase
):
    """dm_env's conformance checks with random in-bounds actions, jamming included."""

    def make_object_under_test(self):
        return suite.reach(time_limit=0.05, random=0, stiffness_actions=True)

    def make_action_sequence(self):
        yield from random_actions(self.environment, 8, seed=1)


# ---- press ------------------------------------------------------------------------------


def test_the_press_reward_is_full_inside_ten_percent_and_a_tenth_sixty_percent_off():
    target = 2.0  # N
    for force in (2.0, 1.801, 2.199):
        assert suite.force_reward(force, target) == 1.0
    for force in (1.79, 2.21):
        assert suite.force_reward(force, target) < 1.0
    assert suite.force_reward(0.8, target) == pytest.approx(0.1)  # -60 %
    assert suite.force_reward(3.2, target) == pytest.approx(0.1)  # +60 %
    assert suite.force_reward(0.0, target) < 1e-3  # no contact: next to nothing


def test_the_press_observes_the_contact_force_in_the_base_frame_and_the_target():
    env = suite.press(random=0, target_force=1.4)
    obs_spec = env.observation_spec()
    assert list(obs_spec) == [
        "module_states", "tip", "pressures", "contact_force", "target_force"
    ]  # fmt: skip
    first = env.reset().observation
    np.testing.assert_array_equal(first["target_force"], [1.4])
    np.testing.assert_array_equal(first["contact_force"], np.zeros(3))  # 20 mm above
    assert 0.09 < first["tip"][2] < 0.11  # m below the mount; the tissue is at 0.12 m
    physics = env.physics
    _, rot = physics.layout.base_frame(physics.data.ptr)
    physics.data.sensordata[physics.layout.contact_sensor] = [0.1, 0.2, 1.3]  # world, N
    np.testing.assert_allclose(physics.contact_force(), rot.T @ [0.1, 0.2, 1.3])
    # the mount hangs the arm: base z is world -z, the tissue's normal is world +z
    np.testing.assert_allclose(physics.contact_force()[2], -1.3, atol=1e-12)
    assert physics.normal_force() == pytest.approx(1.3)
    assert env.task.get_reward(physics) == suite.force_reward(1.3, 1.4) == 1.0  # -7 %


def test_the_controller_presses_the_tissue_to_full_reward():
    target = 1.4  # N: the press demo's 4 mm indentation holds about that
    env = suite.press(
        time_limit=1.5,
        random=0,
        target_force=target,
        environment_kwargs={"control_timestep": 0.005},
    )
    controller = CCController(env.physics.model.ptr)  # 200 Hz: one control update a step
    step = env.reset()
    data = env.physics.data.ptr
    pressed = (DEFAULT.tissue.surface_depth + PRESS_DEPTH) / 2  # m per module
    cc = np.zeros((2, 2, 3))
    cc[:, :, 0] = [[0.055, 0.055], [pressed, pressed]]  # from 10 mm above, 0.8 s down
    ref = controller.prepare(
        np.array([0.0, 0.8]), cc, 1.5, start=controller.layout.bending_states(data)
    )
    forces, rewards = [], []
    for n in range(300):
        step = env.step(controller.update(data, ref, n).ravel())
        forces.append(-step.observation["contact_force"][2])
        rewards.append(step.reward)
    assert step.last()
    assert forces[50] == 0.0 and rewards[50] < 1e-3  # still above the tissue at 0.25 s
    assert np.abs(np.array(forces[-40:]) / target - 1).max() < 0.1  # the last 0.2 s
    assert min(rewards[-40:]) == 1.0
    assert np.abs(step.observation["contact_force"][:2]).max() < 0.05 * target  # normal


def test_the_press_is_deterministic_under_a_seed_and_seeds_start_apart():
    env = suite.press(time_limit=0.1, random=0)
    actions = random_actions(env, 10, seed=3)
    runs = [rollout(suite.press(time_limit=0.1, random=seed), actions) for seed in (5, 5, 6)]
    assert_identical_rollouts(runs[0], runs[1])
    tips = [run[0].observation["tip"] for run in runs]
    assert np.linalg.norm(tips[0][:2] - tips[2][:2]) > 1e-4  # the seeded hinge tilts


def test_the_holdable_force_is_measured_below_the_chambers_axial_force():
    held = suite.holdable_force()
    axial = DEFAULT.module.chamber_area * DEFAULT.module.max_pressure * 3  # N, per module
    # measured 5.77 N (5.75 N with the spatial chamber tendons): above the press demo's 1.4 N,
    # far below the 34 N of the chambers
    assert 3.0 < held < 0.5 * axial


def test_press_targets_are_refused_outside_the_holdable_range_naming_it():
    top = suite.holdable_force() / 1.1
    assert suite.press(target_force=top).task.target_force == top  # the edge is allowed
    with pytest.raises(
        UserInputError,
        match=rf"^target_force=30 N is more than the arm can hold; allowed: 0 < target_force "
        rf"<= {top:.2f} N \(the straight arm held",
    ):
        suite.press(target_force=30.0)
    for bad in (0.0, -1.0, float("nan"), float("inf"), "strong", None):
        with pytest.raises(UserInputError, match=r"allowed: a finite force > 0 N$"):
            suite.press(target_force=bad)


class TestPressConformsToDmEnv(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's conformance checks on the press task, stiffness actions included."""

    def make_object_under_test(self):
        return suite.press(time_limit=0.05, random=0, stiffness_actions=True)

    def make_action_sequence(self):
        yield from random_actions(self.environment, 8, seed=2)


def test_the_tissue_scene_comes_from_the_package():
    xml, assets = suite.get_model_and_assets("tissue")
    tissue = mujoco.MjModel.from_xml_string(xml, assets)
    assert tissue.sensor("tip_contact_force").id >= 0
    with pytest.raises(UserInputError, match="unknown scene 'moon'"):
        suite.get_model_and_assets("moon")
