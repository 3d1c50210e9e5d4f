"""A random policy on close_box through gymnasium: five episodes, the success of each."""

import gymnasium as gym

import harness  # noqa: F401  (registers harness/CloseBox-v0 and the other tasks)

env = gym.make("harness/CloseBox-v0", action_mode="joint_velocity", cameras=("front", "wrist"))
env.action_space.seed(0)
for episode in range(5):
    obs, info = env.reset(seed=episode)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    print(f"seed {info['seed']}: {'success' if info['is_success'] else 'no success'} "
          f"after {info['steps']} steps ({info['instruction']!r})")
env.close()
