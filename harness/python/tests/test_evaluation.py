"""A Python evaluation writes the run folder `harness run` writes, seed for seed: the expert
driven from Python gives the CLI's expert rows, and `harness compare` finds no flipped seed."""

import csv

import numpy as np
import pytest

import harness
from conftest import run_cli

TIMING = {
    "wall_time_s", "policy_hz", "control_hz", "sim_ms_per_step", "render_ms_per_step",
    "policy_ms_per_step", "policy_timing",
}


def rows(folder):
    """A run's rows in (run, trial) order (the CLI's workers write them as they finish)."""
    with open(folder / "episodes.csv", newline="") as f:
        rows = [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]
    return sorted(rows, key=lambda r: (int(r["run"]), int(r["trial"])))


class PlanFollower:
    """The scripted expert from Python: the episode's keyframes, one per action."""

    name = "expert"

    def __init__(self, env):
        self.env, self.plan = env, []

    def reset(self, info):
        self.plan = list(self.env.expert_plan())

    def __call__(self, obs, info):
        return self.plan.pop(0) if self.plan else self.env.expert_plan()[-1]


def test_a_python_evaluation_writes_the_clis_rows_and_compares_equal(tmp_path, harness_command):
    cli_run = tmp_path / "cli"
    done = run_cli(
        harness_command, "--task", "close_box", "--policy", "expert", "--trials", "4",
        "--seed", "7", "--cameras", "none", "--out", str(cli_run),
    )
    assert done.returncode == 0, done.stderr
    env = harness.HarnessEnv("close_box", cameras=())
    table = harness.evaluate(
        PlanFollower(env), "close_box", tmp_path / "py", trials=4, seed=7, env=env
    )
    assert "close_box" in table
    for py_row, cli_row in zip(rows(tmp_path / "py"), rows(cli_run)):
        assert {k: v for k, v in py_row.items() if v != cli_row[k]} == {}, cli_row
    assert len(rows(tmp_path / "py")) == len(rows(cli_run)) == 4
    assert [int(r["seed"]) for r in rows(cli_run)] == [
        harness.episode_seed("close_box", t, base=7) for t in range(4)
    ]
    assert (tmp_path / "py" / "summary.csv").exists() and (tmp_path / "py" / "summary.json").exists()
    compared = run_cli(harness_command, "compare", str(cli_run), str(tmp_path / "py"))
    assert compared.returncode == 0, compared.stdout + compared.stderr


def test_a_failing_policy_is_an_error_row_and_the_evaluation_goes_on(tmp_path):
    calls = []

    def flaky(obs, info):
        calls.append(info["seed"])
        if len(calls) == 1:
            raise RuntimeError("out of memory")
        return np.zeros(8)

    harness.evaluate(
        flaky, "close_box", tmp_path / "run", trials=2, cameras=(), max_steps=2,
        action_mode="joint_velocity",
    )
    first, second = rows(tmp_path / "run")
    assert first["status"] == "error" and "out of memory" in first["error"]
    assert second["status"] == "timeout" and second["steps"] == "2"
    with pytest.raises(ValueError, match="out"):
        harness.evaluate(flaky, "close_box", tmp_path / "run", trials=1, cameras=())
