"""The harness under LeRobot's environment convention: LeRobot's `make_env` imports the module
`gym_<env.type>` and makes `gym_<env.type>/<env.task>`, so `--env.type=harness
--env.task=CloseBox-v0` makes `gym_harness/CloseBox-v0`: the same environment as
`harness/CloseBox-v0`, registered under the name LeRobot looks for."""

import gymnasium as gym

import harness

for _task, _id in harness.ENV_IDS.items():
    _lerobot_id = "gym_harness/" + _id.split("/", 1)[1]
    if _lerobot_id not in gym.registry:
        gym.register(
            id=_lerobot_id,
            entry_point="harness.env:HarnessEnv",
            vector_entry_point="harness.vector:HarnessVectorEnv",
            kwargs={"task": _task},
        )

ENV_IDS = {task: "gym_harness/" + id_.split("/", 1)[1] for task, id_ in harness.ENV_IDS.items()}
