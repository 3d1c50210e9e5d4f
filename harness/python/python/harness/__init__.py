"""The harness from Python: gymnasium environments for its ten tasks.

    import gymnasium as gym
    import harness  # registers harness/CloseBox-v0 ... harness/WipeWhiteboard-v0

    env = gym.make("harness/CloseBox-v0", cameras=("front", "wrist"))
    obs, info = env.reset(seed=0)
"""

import os as _os

# As the binary does: without a session, Mesa's Vulkan device-select layer prints an error per
# instance, and Mesa's shader disk cache is not safe across concurrent processes. Set before the
# native module opens any device.
if "XDG_RUNTIME_DIR" not in _os.environ:
    _os.environ.setdefault("NODEVICE_SELECT", "1")
if "MESA_GLSL_CACHE_DISABLE" not in _os.environ:
    _os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")

from . import _native  # noqa: E402
from ._registration import ENV_IDS, env_id, register_envs  # noqa: E402
from .env import HarnessEnv  # noqa: E402
from .evaluation import evaluate  # noqa: E402
from .vector import HarnessVectorEnv  # noqa: E402

__version__ = _native.__version__

TASKS = tuple(t[0] for t in _native.tasks())
episode_seed = _native.episode_seed
action_bounds = _native.action_bounds
instructions = _native.instructions

register_envs()

__all__ = [
    "ENV_IDS",
    "HarnessEnv",
    "HarnessVectorEnv",
    "TASKS",
    "action_bounds",
    "env_id",
    "evaluate",
    "episode_seed",
    "instructions",
    "register_envs",
]
