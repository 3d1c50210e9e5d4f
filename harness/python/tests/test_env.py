"""The single environment: gymnasium's checker for every task and action mode, seeding, the
observation layout, and clear errors for bad input."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import harness

MODES = ["joint_velocity", "joint_position", "joint_position_delta", "ee_delta", "ee_pose"]


def leaves(obs, prefix=""):
    if isinstance(obs, dict):
        for k, v in obs.items():
            yield from leaves(v, f"{prefix}{k}/")
    else:
        yield prefix.rstrip("/"), obs


def same_obs(a, b):
    la, lb = dict(leaves(a)), dict(leaves(b))
    return la.keys() == lb.keys() and all(np.array_equal(la[k], lb[k]) for k in la)


def test_every_task_is_registered():
    assert len(harness.TASKS) == 10
    for task in harness.TASKS:
        assert harness.env_id(task) in gym.registry
    assert harness.env_id("close_box") == "harness/CloseBox-v0"
    assert harness.env_id("take_umbrella_out_of_umbrella_stand") == (
        "harness/TakeUmbrellaOutOfUmbrellaStand-v0"
    )


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("task", [t for t in harness.TASKS])
def test_gymnasium_env_checker_passes(task, mode):
    env = gym.make(
        harness.env_id(task),
        action_mode=mode,
        cameras=("front",),
        image_size=32,
        render_mode="rgb_array",
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # The checker's warnings point at departures from the API; none is expected but its advice
    # to normalise Box actions to [-1, 1]: actions are in physical units, as RLBench and
    # LeRobot's datasets record them.
    advice = "we recommend using a symmetric and normalized space"
    assert [str(w.message) for w in caught if advice not in str(w.message)] == []
    env.close()


def test_the_default_observation_has_lerobots_layout():
    env = gym.make("harness/CloseBox-v0", depth=True, segmentation=True)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"agent_pos", "pixels", "depth", "segmentation"}
    assert set(obs["pixels"]) == {"front", "wrist"}
    front = obs["pixels"]["front"]
    assert front.shape == (128, 128, 3) and front.dtype == np.uint8
    assert len(np.unique(front.reshape(-1, 3), axis=0)) > 8, "a scene, not a blank image"
    depth = obs["depth"]["front"]
    assert depth.shape == (128, 128, 1) and depth.dtype == np.float32
    assert np.all(np.isfinite(depth)) and depth.min() > 0.1
    ids = obs["segmentation"]["front"]
    assert ids.dtype == np.int32 and len(np.unique(ids)) > 3
    assert obs["agent_pos"].shape == (8,) and obs["agent_pos"].dtype == np.float64
    assert 0.0 <= obs["agent_pos"][7] <= 0.08
    assert info["instruction"] and info["seed"] == 3 and info["is_success"] is False
    assert env.observation_space.contains(obs)
    assert env.action_space.shape == (8,)
    env.close()


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    def rollout(seed):
        env = gym.make("harness/ToiletSeatDown-v0", action_mode="joint_velocity", image_size=48)
        env.action_space.seed(5)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for _ in range(6):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            trace.append((obs, reward, terminated, truncated, info))
        env.close()
        return trace

    a, b, c = rollout(11), rollout(11), rollout(12)
    assert same_obs(a[0], b[0])
    for x, y in zip(a[1:], b[1:]):
        assert same_obs(x[0], y[0]) and x[1:4] == y[1:4]
    assert not same_obs(a[0], c[0])


def test_the_expert_plan_solves_a_task_from_python():
    env = gym.make("harness/CloseBox-v0", cameras=())
    obs, info = env.reset(seed=4)
    plan = env.unwrapped.expert_plan()
    assert len(plan) > 3 and all(k.shape == (8,) for k in plan)
    for keyframe in plan:
        obs, reward, terminated, truncated, info = env.step(keyframe)
        if terminated:
            break
    assert terminated and info["is_success"] and reward == 1.0 and not truncated
    env.close()


def test_episodes_are_truncated_at_the_step_limit():
    env = gym.make("harness/CloseBox-v0", cameras=(), action_mode="joint_velocity", max_steps=3)
    env.reset(seed=0)
    outcomes = [env.step(np.zeros(8))[2:4] for _ in range(3)]
    assert outcomes == [(False, False), (False, False), (False, True)]
    limit = lambda task, **kw: gym.make(task, cameras=(), **kw).unwrapped._max_episode_steps
    assert limit("harness/CloseBox-v0") == 15  # keyframes, as the paper evaluates
    assert limit("harness/CloseBox-v0", action_mode="ee_delta") == 200
    assert limit("harness/WipeWhiteboard-v0") == 400  # the real tasks' own limits
    assert limit("harness/PickAndPlace-v0") == 300


def test_progress_reward_follows_the_tasks_graded_progress():
    env = gym.make("harness/WipeWhiteboard-v0", cameras=(), reward="progress")
    obs, info = env.reset(seed=1)
    assert info["progress"] == 0.0
    _, reward, *_ , info = env.step(np.zeros(7))
    assert reward == info["progress"]
    sparse = gym.make("harness/CloseBox-v0", cameras=())
    assert "progress" not in sparse.reset(seed=1)[1]


def test_render_returns_the_cameras_side_by_side():
    env = gym.make("harness/CloseBox-v0", image_size=40, render_mode="rgb_array")
    env.reset(seed=2)
    frame = env.render()
    assert frame.shape == (40, 80, 3) and frame.dtype == np.uint8


def test_the_appearance_and_perturbations_change_the_images_and_nothing_else():
    frames, states = {}, {}
    for name, kwargs in [
        ("rlbench", dict(appearance="rlbench")),
        ("legacy", dict(appearance="legacy")),
        ("perturbed", dict(perturb="light_color,distractors")),
        ("perturbed again", dict(perturb="distractors, light_color=1")),
    ]:
        env = harness.HarnessEnv("close_box", image_size=48, **kwargs)
        observation, _ = env.reset(seed=4)
        frames[name] = observation["pixels"]["front"]
        states[name] = observation["agent_pos"]
    assert not np.array_equal(frames["rlbench"], frames["legacy"])
    assert not np.array_equal(frames["rlbench"], frames["perturbed"])
    np.testing.assert_array_equal(frames["perturbed"], frames["perturbed again"])
    for name in states:
        np.testing.assert_array_equal(states[name], states["rlbench"])


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        (dict(task="close_boxx"), ValueError, ["task", "close_box"]),
        (dict(task="close_box", action_mode="teleport"), ValueError, ["action_mode", "ee_pose"]),
        (dict(task="close_box", cameras=["ceiling"]), ValueError, ["cameras", "ceiling", "front"]),
        (dict(task="close_box", image_size=0), ValueError, ["image_size"]),
        (dict(task="close_box", image_size="big"), TypeError, ["image_size"]),
        (dict(task="close_box", variation=7), ValueError, ["variation"]),
        (dict(task="close_box", variation=-1), ValueError, ["variation"]),
        (dict(task="close_box", grasp="glue"), ValueError, ["grasp", "attach"]),
        (dict(task="close_box", appearance="photoreal"), ValueError, ["appearance", "rlbench"]),
        (dict(task="close_box", appearance=1), TypeError, ["appearance"]),
        (dict(task="close_box", perturb="fog"), ValueError, ["perturb", "fog", "light_color"]),
        (dict(task="close_box", reward="dense"), ValueError, ["reward", "sparse"]),
        (dict(task="close_box", render_mode="human"), ValueError, ["render_mode"]),
        (dict(task="close_box", max_steps=0), ValueError, ["max_steps"]),
        (dict(task="close_box", cameras=3), TypeError, ["cameras"]),
        (dict(task="close_box", cameras=(), depth=True), ValueError, ["depth", "camera"]),
        (dict(task=5), TypeError, ["task"]),
    ],
)
def test_bad_settings_raise_errors_that_name_the_argument(kwargs, error, words):
    with pytest.raises(error) as raised:
        harness.HarnessEnv(**kwargs)
    for word in words:
        assert word in str(raised.value)


def test_an_unknown_environment_id_is_gymnasiums_error():
    with pytest.raises(gym.error.NameNotFound):
        gym.make("harness/CloseTheFridge-v0")


def test_bad_actions_and_options_raise_and_leave_the_episode_usable():
    env = gym.make("harness/CloseBox-v0", cameras=())
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(8))
    env.reset(seed=0)
    before = env.unwrapped.state_hash()
    bad = [
        (np.zeros(7), ValueError, "shape"),
        (np.zeros((2, 8)), ValueError, "shape"),
        (np.full(8, np.nan), ValueError, "non-finite"),
        ([0.5, 0.0, 1.0, np.inf, 0, 0, 0, 1], ValueError, "non-finite"),
        ([0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0], ValueError, "quaternion"),
        ("forward", TypeError, "action"),
        (None, TypeError, "action"),
    ]
    for action, error, word in bad:
        with pytest.raises(error) as raised:
            env.unwrapped.step(action)
        assert word in str(raised.value)
    assert env.unwrapped.state_hash() == before
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"variation": 1})
    with pytest.raises(TypeError, match="options"):
        env.reset(options=[1])
    env.reset(seed=0, options={})
    assert env.unwrapped.state_hash() == before
    env.step(env.unwrapped.expert_plan()[0])
    assert env.unwrapped.state_hash() != before


def test_a_failing_simulation_ends_the_episode_and_never_escapes_as_a_panic():
    # Full-range random joint velocities drive the arm into the table at its limits; rapier's
    # solver can panic on the state that follows. Whatever happens, no exception (least of all
    # a PanicException) escapes: an error ends its episode with `info["error"]`, and the next
    # reset starts a good one.
    env = gym.make("harness/CloseBox-v0", action_mode="joint_velocity", cameras=())
    env.action_space.seed(0)
    errors = 0
    for seed in range(5):
        env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
        if "error" in info:
            errors += 1
            assert terminated and not info["is_success"]
            assert "simulation" in info["error"]
            # Stepping on after the error says to reset (the world may be broken).
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                after = env.unwrapped.step(env.action_space.sample())
            assert after[2] and "reset" in after[4]["error"]
    print(f"{errors} of 5 episodes ended with a simulation error")
