"""Settings checks, observation and action spaces, and the observation buffers the native code
fills, shared by the single and the vector environment."""

import numbers

import numpy as np
from gymnasium import spaces

from . import _native

AGENT_POS_DIM = 8
REWARDS = ("sparse", "progress")


def check_settings(
    task,
    variation,
    action_mode,
    cameras,
    image_size,
    grasp,
    appearance,
    perturb,
    depth,
    segmentation,
    max_steps,
    reward,
    render_mode,
):
    """Type checks the native constructor would make less clearly: TypeError or ValueError, each
    naming the argument. Values are checked natively (an unknown task, camera or mode)."""

    def integer(name, value, optional=False):
        if optional and value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name}: expected an int, got {type(value).__name__} {value!r}")
        if value < 0:
            raise ValueError(f"{name}: must not be negative, got {value}")
        return int(value)

    def text(name, value, optional=False):
        if optional and value is None:
            return None
        if not isinstance(value, str):
            raise TypeError(f"{name}: expected a str, got {type(value).__name__} {value!r}")
        return value

    def flag(name, value):
        if not isinstance(value, (bool, np.bool_)):
            raise TypeError(f"{name}: expected a bool, got {type(value).__name__} {value!r}")
        return bool(value)

    text("task", task)
    if cameras is None:
        cameras = []
    elif isinstance(cameras, str):
        cameras = [c.strip() for c in cameras.split(",") if c.strip() and c.strip() != "none"]
    else:
        try:
            cameras = list(cameras)
        except TypeError:
            raise TypeError(
                f"cameras: expected camera names (a list or a comma-separated str), got {cameras!r}"
            ) from None
        for c in cameras:
            text("cameras", c)
    if reward not in REWARDS:
        raise ValueError(f"reward: expected one of {', '.join(REWARDS)}, got {reward!r}")
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
    if render_mode == "rgb_array" and not cameras:
        raise ValueError("render_mode: 'rgb_array' renders the cameras, and cameras is empty")
    return dict(
        task=task,
        variation=integer("variation", variation),
        action_mode=text("action_mode", action_mode, optional=True),
        cameras=cameras,
        image_size=integer("image_size", image_size),
        grasp=text("grasp", grasp),
        appearance=text("appearance", appearance),
        perturb=text("perturb", perturb, optional=True),
        depth=flag("depth", depth),
        segmentation=flag("segmentation", segmentation),
        max_steps=integer("max_steps", max_steps, optional=True),
    )


def action_space(native) -> spaces.Box:
    low, high = _native.action_bounds(native.action_mode)
    return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)


# Measured joints can pass their limits by a little (the PD loop's overshoot, contact); the
# space's bounds leave that much room so that every observation lies in it.
JOINT_MARGIN = 0.1
GRIPPER_MAX = 0.1


def agent_pos_space() -> spaces.Box:
    low, high = _native.action_bounds("joint_position")
    low = np.array(low[:7] + [0.0]) - np.r_[np.full(7, JOINT_MARGIN), 0.0]
    high = np.array(high[:7] + [GRIPPER_MAX]) + np.r_[np.full(7, JOINT_MARGIN), 0.0]
    return spaces.Box(low, high, dtype=np.float64)


def observation_space(native) -> spaces.Dict:
    size = native.image_size
    entries = {"agent_pos": agent_pos_space()}
    if native.cameras:
        entries["pixels"] = spaces.Dict(
            {c: spaces.Box(0, 255, (size, size, 3), np.uint8) for c in native.cameras}
        )
    if native.depth:
        entries["depth"] = spaces.Dict(
            {c: spaces.Box(0.0, np.inf, (size, size, 1), np.float32) for c in native.cameras}
        )
    if native.segmentation:
        entries["segmentation"] = spaces.Dict(
            {
                c: spaces.Box(0, np.iinfo(np.int32).max, (size, size, 1), np.int32)
                for c in native.cameras
            }
        )
    return spaces.Dict(entries)


class Buffers:
    """The arrays a batch of n episodes writes into (episode first)."""

    def __init__(self, native, n):
        size, cameras = native.image_size, native.cameras
        self.agent_pos = np.zeros((n, AGENT_POS_DIM), np.float64)
        self.rgb = [np.zeros((n, size, size, 3), np.uint8) for _ in cameras]
        self.depth = [np.zeros((n, size, size, 1), np.float32) for _ in cameras] if native.depth else []
        self.segmentation = (
            [np.zeros((n, size, size, 1), np.int32) for _ in cameras] if native.segmentation else []
        )
        self.cameras = list(cameras)

    def run(self, native, seeds, actions):
        return native.run(seeds, actions, self.agent_pos, self.rgb, self.depth, self.segmentation)

    def observation(self, index=None, copy=True):
        """One episode's observation (index), or the batch's (index None)."""

        def take(a):
            a = a if index is None else a[index]
            return a.copy() if copy else a

        obs = {"agent_pos": take(self.agent_pos)}
        if self.cameras:
            obs["pixels"] = {c: take(a) for c, a in zip(self.cameras, self.rgb)}
        if self.depth:
            obs["depth"] = {c: take(a) for c, a in zip(self.cameras, self.depth)}
        if self.segmentation:
            obs["segmentation"] = {c: take(a) for c, a in zip(self.cameras, self.segmentation)}
        return obs


def as_actions(action, shape, name="action"):
    """`action` as a float64 array of `shape`, or a TypeError / ValueError naming it."""
    if action is None:
        raise TypeError(f"{name}: expected numbers, got None")
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected numbers, got {action!r}") from None
    if array.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: holds a non-finite value (NaN or infinity): {array.tolist()}")
    return np.ascontiguousarray(array)


def check_options(options):
    if options is None:
        return
    if not isinstance(options, dict):
        raise TypeError(f"options: expected a dict or None, got {type(options).__name__}")
    if options:
        raise ValueError(
            f"options: unknown key(s) {sorted(map(str, options))}; these environments take none "
            "(choose the task's variation with gym.make(..., variation=N))"
        )


def reward_of(reward, report):
    if reward == "progress" and report["progress"] is not None:
        return float(report["progress"])
    return 1.0 if report["success"] else 0.0


def info_of(task, report):
    info = {
        "is_success": bool(report["success"]),
        "instruction": report["instruction"],
        "seed": report["seed"],
        "steps": report["steps"],
        "task": task,
    }
    # Only tasks with a graded progress have one (NaN would make equal infos compare unequal).
    if report["progress"] is not None:
        info["progress"] = float(report["progress"])
    if report["error"] is not None:
        info["error"] = report["error"]
    return info
