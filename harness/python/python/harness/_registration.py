"""gymnasium ids for the tasks: `harness/<CamelCaseTask>-v0`, with a native vector entry point."""

import gymnasium as gym

from . import _native


def env_id(task: str) -> str:
    """`close_box` -> `harness/CloseBox-v0`."""
    return "harness/" + "".join(part.capitalize() for part in task.split("_")) + "-v0"


ENV_IDS = {task[0]: env_id(task[0]) for task in _native.tasks()}


def register_envs() -> None:
    """Registers every task (idempotent: importing `harness` twice registers once)."""
    for task, id_ in ENV_IDS.items():
        if id_ in gym.registry:
            continue
        gym.register(
            id=id_,
            entry_point="harness.env:HarnessEnv",
            vector_entry_point="harness.vector:HarnessVectorEnv",
            kwargs={"task": task},
        )
