"""One task as a gymnasium environment, on the harness's engine (a native batch of one)."""

import warnings

import gymnasium as gym
import numpy as np

from . import _native, _spaces

# Seeds drawn for resets without one: the range numpy draws uint64s from and Python ints keep.
_SEED_RANGE = 2**63


class HarnessEnv(gym.Env):
    """A harness task, stepped action by action.

    - `reset(seed=s)` starts the episode `harness run` plays for seed s (the seed column of a run's
      `episodes.csv`; `harness.episode_seed(task, trial)` gives a run's seeds); `reset()` draws
      the next seed from the environment's generator.
    - Observations: `agent_pos` (7 arm joints in rad, then the gripper opening in m, float64),
      `pixels/<camera>` (HxWx3 uint8), and on request `depth/<camera>` (HxWx1 metres, float32)
      and `segmentation/<camera>` (HxWx1 body ids, int32).
    - Actions: a Box in the action mode's bounds (`harness.action_bounds`); the controller clamps
      values beyond its limits, non-finite values raise ValueError.
    - Reward: 1.0 while the task's success conditions hold, else 0.0 (`reward="sparse"`); with
      `reward="progress"`, the task's graded progress where it has one (wipe_whiteboard,
      sweep_to_dustpan). `terminated` at success, `truncated` at the task's step limit in the
      action mode (15 keyframes for `ee_pose`; 200 steps in the other modes, 300 for
      pick_and_place and 400 for wipe_whiteboard) or `max_steps`.
    - `info`: `is_success`, `instruction`, `seed`, `steps`, `task`, `progress` where the task has
      a graded progress, and `error` when the simulation could not go on (the episode then ends
      with `terminated=True`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task,
        *,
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
        settings = _spaces.check_settings(
            task, variation, action_mode, cameras, image_size, grasp, appearance, perturb,
            depth, segmentation, max_steps, reward, render_mode,
        )
        self._native = _native.NativeEnvs(count=1, threads=1, **settings)
        self._buffers = _spaces.Buffers(self._native, 1)
        self.task = self._native.task
        self.action_mode = self._native.action_mode
        self.reward_type = reward
        self.render_mode = render_mode
        self.action_space = _spaces.action_space(self._native)
        self.observation_space = _spaces.observation_space(self._native)
        self._max_episode_steps = self._native.max_steps
        self._action_shape = (self._native.action_dim,)
        self._started = False
        self._ended = False
        self.last_report = None
        self.task_description = ""

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        _spaces.check_options(options)
        episode_seed = seed if seed is not None else int(self.np_random.integers(_SEED_RANGE))
        (report,) = self._buffers.run(self._native, [int(episode_seed)], None)
        self.last_report = report
        info = _spaces.info_of(self.task, report)
        if "error" in info:
            raise RuntimeError(f"{self.task} seed {episode_seed}: {info['error']}")
        self._started, self._ended = True, False
        self.task_description = info["instruction"]
        return self._buffers.observation(0), info

    def step(self, action):
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        action = _spaces.as_actions(action, self._action_shape)
        (report,) = self._buffers.run(self._native, [None], action[None, :])
        self.last_report = report
        info = _spaces.info_of(self.task, report)
        reward = _spaces.reward_of(self.reward_type, report)
        terminated = info["is_success"]
        if "error" in info:
            warnings.warn(f"{self.task} seed {info['seed']}: {info['error']}; the episode ends")
            terminated = True
        truncated = not terminated and info["steps"] >= self._max_episode_steps
        self._ended = terminated or truncated
        return self._buffers.observation(0), reward, terminated, truncated, info

    def expert_plan(self):
        """The task's scripted expert for this episode: its keyframes as `ee_pose` actions (x, y,
        z, qw, qx, qy, qz, gripper). Privileged information (the scene's true poses), for
        demonstrations and checks; `harness run --policy expert` sends them one per action."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before expert_plan()")
        return [np.array(k, np.float64) for k in self._native.expert_plan(0)]

    def state_hash(self):
        """A hash of every body's pose and velocity now: equal hashes, equal worlds."""
        return self._native.state_hash(0)

    def render(self):
        """The cameras' last images side by side (HxCWx3 uint8), for `render_mode="rgb_array"`."""
        if self.render_mode != "rgb_array":
            return None
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before render()")
        return np.concatenate([rgb[0] for rgb in self._buffers.rgb], axis=1)

    def close(self):
        # Frees the worlds and the renderer's GPU device now rather than at garbage collection.
        self._native = None
        self._started = False
        super().close()
