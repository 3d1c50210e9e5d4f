"""Evaluating a Python policy as `harness run` evaluates one: the same seeded episodes, the same
`episodes.csv` and summary (written through the results crate), so that `harness compare` can
set a Python evaluation against a CLI run seed by seed."""

import json
import math
import time

from . import _native
from .env import HarnessEnv


def evaluate(
    policy,
    task,
    out,
    *,
    trials=25,
    runs=1,
    seed=0,
    variation=0,
    policy_name=None,
    env=None,
    **env_kwargs,
):
    """Runs `policy` over `runs` x `trials` episodes of `task` and writes the run folder `out`.

    `policy(obs, info)` returns an action; `policy.reset(info)`, if it has one, is called at the
    start of each episode (`info` holds the instruction and the seed). Episode (run r, trial t)
    is seeded with `harness.episode_seed(task, t, base=seed, variation=variation, run=r)`, as
    `harness run --seed SEED` seeds it. An episode ends at the task's success or its step limit
    (`terminated` / `truncated`); a policy that raises, or returns an action the environment
    refuses, ends its episode as an `error` row, and the evaluation goes on. Each row is on disk
    as soon as its episode ends. Returns the summary table `harness run` prints.
    `env_kwargs` go to the environment (`action_mode`, `cameras`, `image_size`, `grasp`, ...);
    or pass `env`, a `HarnessEnv` of `task` the policy may also hold (it is closed at the end).
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials: expected an int of at least 1, got {trials!r}")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ValueError(f"runs: expected an int of at least 1, got {runs!r}")
    if env is None:
        env = HarnessEnv(task, variation=variation, **env_kwargs)
    elif env_kwargs:
        raise ValueError(f"env_kwargs: give them to the env you pass, not here ({sorted(env_kwargs)})")
    elif not isinstance(env, HarnessEnv) or env.task != task:
        raise ValueError(f"env: expected a HarnessEnv of {task!r}, got {env!r}")
    name = policy_name or getattr(policy, "name", None) or type(policy).__name__
    variation_name = _native.variation_name(env.task, variation)
    writer = _native.RunWriter(str(out))
    try:
        for run in range(runs):
            for trial in range(trials):
                episode_seed = _native.episode_seed(
                    env.task, trial, base=seed, variation=variation, run=run
                )
                record = _episode(env, policy, episode_seed)
                record.update(
                    task=env.task,
                    variation=variation_name,
                    variation_index=variation,
                    run=run,
                    trial=trial,
                    seed=episode_seed,
                    policy=name,
                    checkpoint_hash="",
                    action_mode=env.action_mode,
                )
                # JSON has no NaN: a rate of an episode without steps goes as null.
                writer.write(json.dumps({k: _column(k, v) for k, v in record.items()}))
        return writer.finish()
    finally:
        env.close()


# The time and rate columns travel as `repr` strings (None for NaN): the writer parses those
# exactly, where a JSON number may come back a unit in the last place off.
_FLOAT_COLUMNS = {
    "sim_time_s", "wall_time_s", "policy_hz", "control_hz", "sim_ms_per_step",
    "render_ms_per_step", "policy_ms_per_step",
}


def _column(key, value):
    if isinstance(value, float) and math.isnan(value):
        return None
    if key in _FLOAT_COLUMNS and isinstance(value, (int, float)):
        return repr(float(value))
    return value


def _episode(env, policy, episode_seed):
    began = time.perf_counter()
    policy_seconds = 0.0
    success_once, first_success, error = False, None, None
    obs, info = env.reset(seed=episode_seed)
    report = env.last_report
    try:
        if hasattr(policy, "reset"):
            policy.reset(info)
    except Exception as e:  # a policy's failure is its episode's result, as in `harness run`
        error = f"policy: {e}"
    while error is None:
        t = time.perf_counter()
        try:
            action = policy(obs, info)
        except Exception as e:
            error = f"policy: {e}"
            break
        policy_seconds += time.perf_counter() - t
        try:
            obs, _, terminated, truncated, info = env.step(action)
        except (TypeError, ValueError) as e:
            error = str(e)
            break
        report = env.last_report
        if "error" in info:
            error = info["error"]
            break
        if info["is_success"] and not success_once:
            success_once, first_success = True, info["steps"]
        if terminated or truncated:
            break
    steps = report["steps"]
    loop_seconds = report["physics_seconds"] + report["render_seconds"] + policy_seconds

    def rate(seconds):
        return steps / seconds if seconds > 0 and steps > 0 else math.nan

    def per_step(seconds):
        return 1000.0 * seconds / steps if steps > 0 else math.nan

    return dict(
        instruction=report["instruction"],
        success_once=success_once,
        success_at_end=bool(report["success"]) and error is None,
        first_success_step=first_success,
        steps=steps,
        control_steps=report["control_steps"],
        status="error" if error is not None else ("ok" if success_once else "timeout"),
        error=error or "",
        progress=report["progress"],
        rejected_actions=0,
        recording="",
        video="",
        policy_notes="",
        sim_time_s=report["sim_time"],
        wall_time_s=time.perf_counter() - began,
        policy_hz=rate(policy_seconds),
        control_hz=rate(loop_seconds),
        sim_ms_per_step=per_step(report["physics_seconds"]),
        render_ms_per_step=per_step(report["render_seconds"]),
        policy_ms_per_step=per_step(policy_seconds),
        policy_timing="",
    )
