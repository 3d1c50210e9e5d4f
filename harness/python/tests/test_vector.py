"""The native vector env: gymnasium's VectorEnv API, next-step autoreset, and step-for-step
agreement with single environments seeded seed + i."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import harness

from test_env import same_obs


def test_make_vec_gives_the_native_vector_env():
    envs = gym.make_vec("harness/CloseBox-v0", num_envs=3, cameras=("front",), image_size=32)
    assert isinstance(envs, harness.HarnessVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, infos = envs.reset(seed=10)
    assert obs["pixels"]["front"].shape == (3, 32, 32, 3)
    assert obs["agent_pos"].shape == (3, 8)
    assert list(infos["seed"]) == [10, 11, 12]
    assert envs.observation_space.contains(obs)
    assert envs.action_space.shape == (3, 8)
    envs.close()


@pytest.mark.parametrize("threads", [1, 2])
def test_the_vector_env_matches_single_envs_step_for_step(threads):
    n, seed, steps = 3, 40, 12
    kwargs = dict(action_mode="joint_velocity", cameras=("front", "wrist"), image_size=24, max_steps=4)
    envs = gym.make_vec("harness/CloseLaptopLid-v0", num_envs=n, num_threads=threads, **kwargs)
    singles = [gym.make("harness/CloseLaptopLid-v0", **kwargs) for _ in range(n)]
    rng = np.random.default_rng(0)
    low, high = envs.single_action_space.low, envs.single_action_space.high

    obs, infos = envs.reset(seed=seed)
    single_obs = [env.reset(seed=seed + i) for i, env in enumerate(singles)]
    for i in range(n):
        assert same_obs({k: v[i] if not isinstance(v, dict) else {c: a[i] for c, a in v.items()}
                         for k, v in obs.items()}, single_obs[i][0])
    done = np.zeros(n, dtype=bool)
    resets = 0
    for _ in range(steps):
        actions = rng.uniform(low, high, size=(n, len(low))) * 0.3
        obs, rewards, terminated, truncated, infos = envs.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # next-step autoreset: this step reset env i and ignored its action
                o, info = env.reset()
                r, term, trunc = 0.0, False, False
                resets += 1
            else:
                o, r, term, trunc, info = env.step(actions[i])
            view = {k: v[i] if not isinstance(v, dict) else {c: a[i] for c, a in v.items()}
                    for k, v in obs.items()}
            assert same_obs(view, o), f"env {i}"
            assert (rewards[i], terminated[i], truncated[i]) == (r, term, trunc)
            assert infos["seed"][i] == info["seed"] and infos["steps"][i] == info["steps"]
        done = terminated | truncated
    assert resets >= n, "the episodes ended and were reset within the test"
    envs.close()


def test_a_reset_without_a_seed_continues_each_envs_generator():
    envs = gym.make_vec("harness/CloseBox-v0", num_envs=2, cameras=())
    singles = [gym.make("harness/CloseBox-v0", cameras=()) for _ in range(2)]
    envs.reset(seed=5)
    for i, env in enumerate(singles):
        env.reset(seed=5 + i)
    for _ in range(2):
        _, infos = envs.reset()
        assert list(infos["seed"]) == [env.reset()[1]["seed"] for env in singles]


def test_vector_errors_name_the_argument():
    with pytest.raises(ValueError, match="num_envs"):
        harness.HarnessVectorEnv("close_box", num_envs=0)
    with pytest.raises(ValueError, match="num_threads"):
        harness.HarnessVectorEnv("close_box", num_envs=2, num_threads=0)
    envs = harness.HarnessVectorEnv("close_box", num_envs=2, cameras=())
    with pytest.raises(ValueError, match="seed"):
        envs.reset(seed=[1, 2, 3])
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((3, 8)))
    actions = np.zeros((2, 8))
    actions[1, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        envs.step(actions)
    actions = np.zeros((2, 8))  # ee_pose keyframes; env 1's quaternion is zero
    actions[:, :3] = [0.3, 0.0, 1.1]
    actions[:, 3] = 1.0
    actions[1, 3] = 0.0
    with pytest.raises(ValueError, match=r"action\[1\]"):
        envs.step(actions)
