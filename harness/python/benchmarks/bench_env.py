"""Python-side throughput of the gymnasium environments: env steps per second of one env and of
the native vector env, with the cameras rendered every step. Prints one JSON object.

    python bench_env.py [--task pick_and_place] [--steps 200] [--num-envs 4] [--threads 2]

A step is one control period in `ee_delta` (the real tasks' mode), so the figure compares with
`harness bench episode --task pick_and_place` (actions/s of the CLI's own loop) and with
MuJoCo's Python control loop on the anchor scene (one render + 25 substeps per control step);
`scripts/bench_python_env.sh` runs all three interleaved.
"""

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np

import harness


def timed(step, n):
    began = time.perf_counter()
    for _ in range(n):
        step()
    return time.perf_counter() - began


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="pick_and_place")
    ap.add_argument("--steps", type=int, default=200, help="steps per measurement")
    ap.add_argument("--num-envs", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cameras", default="front,wrist")
    ap.add_argument("--image-size", type=int, default=128)
    ap.add_argument("--only", choices=["single", "vector"], help="measure one of the two")
    args = ap.parse_args()
    kwargs = dict(action_mode="ee_delta", cameras=args.cameras, image_size=args.image_size)
    rng = np.random.default_rng(0)

    env = gym.make(harness.env_id(args.task), **kwargs)
    env.reset(seed=0)
    dim = env.action_space.shape[0]
    # Small TCP moves with the gripper open: the arm sweeps without leaving the table.
    actions = rng.normal(0.0, 0.005, size=(args.steps, dim))
    actions[:, -1] = 1.0
    counter = iter(range(10**9))

    def single_step():
        _, _, terminated, truncated, _ = env.step(actions[next(counter) % args.steps])
        if terminated or truncated:
            env.reset()

    single = None
    if args.only != "vector":
        single_step()  # warm-up (shader compilation)
        single = round(args.steps / timed(single_step, args.steps), 1)
    env.close()
    vector = None
    if args.only == "single":
        return report(args, single, vector)

    envs = gym.make_vec(
        harness.env_id(args.task), num_envs=args.num_envs, num_threads=args.threads, **kwargs
    )
    envs.reset(seed=0)
    batch = np.repeat(actions[:, None, :], args.num_envs, axis=1)

    def vector_step():
        envs.step(batch[next(counter) % args.steps])

    vector_step()
    n = max(1, args.steps // args.num_envs)
    vector = round(n * args.num_envs / timed(vector_step, n), 1)
    envs.close()
    report(args, single, vector)


def report(args, single, vector):
    print(json.dumps({
        "what": "env steps per wall second from Python, cameras rendered every step",
        "task": args.task,
        "action_mode": "ee_delta",
        "cameras": args.cameras,
        "image_size": args.image_size,
        "cpus": os.cpu_count(),
        "single_env_steps_per_s": single,
        "vector_env": {"num_envs": args.num_envs, "threads": args.threads},
        "vector_env_steps_per_s": vector,
    }))


if __name__ == "__main__":
    main()
