"""The harness as a LeRobot environment type (`--env.type=harness`): an `EnvConfig` registered
with LeRobot's config registry, whose features map the harness's observation names onto
LeRobot's (`agent_pos` -> `observation.state`, `pixels/<camera>` ->
`observation.images.<camera>`). Importing it needs LeRobot; LeRobot then makes the environment
through `gym_harness` (see that module)."""

from dataclasses import dataclass, field
from typing import Optional

import harness

try:
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.envs.configs import EnvConfig
except ImportError as e:  # pragma: no cover - only without LeRobot
    raise ImportError(
        "lerobot_env_harness registers the harness with LeRobot, which is not installed here "
        "(pip install lerobot); the environments themselves need only `import harness`"
    ) from e

_TASK_OF_ID = {id_.split("/", 1)[1]: task for task, id_ in harness.ENV_IDS.items()}


@EnvConfig.register_subclass("harness")
@dataclass
class HarnessEnvConfig(EnvConfig):
    task: Optional[str] = "CloseBox-v0"
    fps: int = 20
    # None: the task's step limit in its action mode (15 keyframes for ee_pose, 200 steps otherwise).
    episode_length: Optional[int] = None
    action_mode: Optional[str] = None
    cameras: str = "front,wrist"
    image_size: int = 128
    render_mode: str = "rgb_array"
    features: dict = field(default_factory=dict)
    features_map: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.task not in _TASK_OF_ID:
            raise ValueError(
                f"env.task: unknown harness task {self.task!r}; the tasks are "
                + ", ".join(sorted(_TASK_OF_ID))
            )
        probe = harness.HarnessEnv(
            _TASK_OF_ID[self.task],
            action_mode=self.action_mode,
            cameras=self.cameras,
            image_size=self.image_size,
        )
        cameras = list(probe.observation_space["pixels"].spaces) if self.cameras else []
        self.features = {
            "action": PolicyFeature(type=FeatureType.ACTION, shape=probe.action_space.shape),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(8,)),
        }
        self.features_map = {"action": "action", "agent_pos": "observation.state"}
        for camera in cameras:
            key = f"pixels/{camera}"
            self.features[key] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.image_size, self.image_size, 3)
            )
            self.features_map[key] = f"observation.images.{camera}"
        if self.episode_length is None:
            self.episode_length = probe._max_episode_steps
        probe.close()

    @property
    def gym_kwargs(self) -> dict:
        return {
            "action_mode": self.action_mode,
            "cameras": self.cameras,
            "image_size": self.image_size,
            "render_mode": self.render_mode,
            "max_episode_steps": self.episode_length,
        }
