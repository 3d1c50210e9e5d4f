"""LeRobot's `lerobot-eval` with the harness registered as `--env.type=harness`:

    python -m lerobot_env_harness.eval --env.type=harness --env.task=CloseBox-v0 \
        --policy.path=YOUR/POLICY --eval.n_episodes=25 --eval.batch_size=5

(LeRobot 0.4 imports third-party robots, cameras, teleoperators and policies by their package
names, not environments, so the config is registered here before LeRobot parses the flags.)
"""

import lerobot_env_harness  # noqa: F401  (registers the `harness` EnvConfig)
from lerobot.scripts.lerobot_eval import main

if __name__ == "__main__":
    main()
