"""N episodes of one task stepped together on Rust threads: gymnasium's VectorEnv with
next-step autoreset, filling preallocated numpy arrays with the GIL released."""

import os

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from . import _native, _spaces
from .env import _SEED_RANGE


class HarnessVectorEnv(gym.vector.VectorEnv):
    """`gym.make_vec("harness/CloseBox-v0", num_envs=N)`: env i is seeded with seed + i and is,
    step for step, the single env `gym.make(...)` reset with that seed (tested). After an episode
    ends, the next `step` resets that env and ignores its action (`AutoresetMode.NEXT_STEP`).
    `num_threads` (default: the CPUs, at most N) sets how many episodes step at once; results do
    not depend on it. Observations and infos are batched as gymnasium batches them; with
    `copy=False` the returned arrays are the buffers the next step overwrites."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        task,
        num_envs=1,
        *,
        num_threads=None,
        copy=True,
        variation=0,
        action_mode=None,
        cameras=("front", "wrist"),
        image_size=128,
        grasp="attach",
        appearance="rlbench",
        perturb=None,
        depth=False,
        segmentation=False,
        max_steps=None,
        reward="sparse",
        render_mode=None,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: expected an int of at least 1, got {num_envs!r}")
        if num_threads is None:
            num_threads = min(num_envs, os.cpu_count() or 1)
        if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1:
            raise ValueError(f"num_threads: expected an int of at least 1, got {num_threads!r}")
        settings = _spaces.check_settings(
            task, variation, action_mode, cameras, image_size, grasp, appearance, perturb,
            depth, segmentation, max_steps, reward, render_mode,
        )
        self._native = _native.NativeEnvs(count=num_envs, threads=num_threads, **settings)
        self._buffers = _spaces.Buffers(self._native, num_envs)
        self.num_envs = num_envs
        self.num_threads = num_threads
        self.copy = copy
        self.task = self._native.task
        self.action_mode = self._native.action_mode
        self.reward_type = reward
        self.render_mode = render_mode
        self.single_action_space = _spaces.action_space(self._native)
        self.single_observation_space = _spaces.observation_space(self._native)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._max_episode_steps = self._native.max_steps
        self._generators = [None] * num_envs
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._started = False
        self.task_description = [""] * num_envs

    def _draw_seed(self, i):
        return int(self._generators[i].integers(_SEED_RANGE))

    def reset(self, *, seed=None, options=None):
        _spaces.check_options(options)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int) and not isinstance(seed, bool):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: one per env ({self.num_envs}), got {len(seeds)}")
        episode_seeds = []
        for i, s in enumerate(seeds):
            if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0):
                raise ValueError(f"seed: expected non-negative ints or None, got {s!r}")
            # As gymnasium's Env.reset: a seed reseeds the env's generator, no seed keeps it.
            if s is not None or self._generators[i] is None:
                self._generators[i], _ = seeding.np_random(None if s is None else int(s))
            episode_seeds.append(int(s) if s is not None else self._draw_seed(i))
        reports = self._buffers.run(self._native, episode_seeds, None)
        infos = {}
        for i, report in enumerate(reports):
            info = _spaces.info_of(self.task, report)
            if "error" in info:
                raise RuntimeError(f"{self.task} seed {episode_seeds[i]}: {info['error']}")
            self.task_description[i] = info["instruction"]
            infos = self._add_info(infos, info, i)
        self._autoreset[:] = False
        self._started = True
        return self._buffers.observation(copy=self.copy), infos

    def step(self, actions):
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        actions = _spaces.as_actions(
            actions, (self.num_envs, self._native.action_dim), name="actions"
        )
        seeds = [self._draw_seed(i) if self._autoreset[i] else None for i in range(self.num_envs)]
        reports = self._buffers.run(self._native, seeds, actions)
        rewards = np.zeros(self.num_envs, dtype=np.float64)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos = {}
        for i, report in enumerate(reports):
            info = _spaces.info_of(self.task, report)
            if seeds[i] is None:
                rewards[i] = _spaces.reward_of(self.reward_type, report)
                terminated[i] = info["is_success"] or "error" in info
                truncated[i] = not terminated[i] and info["steps"] >= self._max_episode_steps
            elif "error" in info:
                raise RuntimeError(f"{self.task} seed {seeds[i]}: {info['error']}")
            else:
                self.task_description[i] = info["instruction"]
            infos = self._add_info(infos, info, i)
        self._autoreset = terminated | truncated
        obs = self._buffers.observation(copy=self.copy)
        return obs, rewards, terminated, truncated, infos

    def render(self):
        """Each env's cameras side by side, one image per env (a tuple)."""
        if self.render_mode != "rgb_array":
            return None
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before render()")
        return tuple(
            np.concatenate([rgb[i] for rgb in self._buffers.rgb], axis=1)
            for i in range(self.num_envs)
        )

    def close_extras(self, **kwargs):
        self._native = None
        self._started = False
