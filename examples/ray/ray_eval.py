"""A sharded harness run on a Ray cluster: one Ray task per shard, failed shards retried with
--resume, the merge at the end.

    ray start --head                   # or an existing cluster (RAY_ADDRESS, or --address)
    python examples/ray/ray_eval.py --shards 8 --cpus-per-shard 2 --run-dir /shared/sweep \\
        -- --task all --runs 3

Everything after `--` is the harness run's options. Each task runs `harness --shard auto` as a
subprocess with RANK and WORLD_SIZE set to its shard, its --workers equal to the CPUs Ray gave it,
and its folder RUN_DIR/shard-RANK on storage every node sees. A shard whose harness fails (a
crash, a kill, a lost node) is retried by Ray; the retry finds the shard's run.json and finishes it
with --resume, so no episode is lost or run twice. When every shard is done the driver runs
`harness merge` into RUN_DIR/merged and prints its table. Progress (finished episodes, from the
shards' episodes.csv) is printed every few seconds.
"""

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import ray


def finished_episodes(shard_dir: Path) -> int:
    """Whole rows of a shard's episodes.csv (the harness writes each one as it finishes)."""
    try:
        with open(shard_dir / "episodes.csv", "rb") as f:
            lines = f.read().split(b"\n")
    except FileNotFoundError:
        return 0
    # The header, then one line per episode; a line without its newline was cut short.
    return max(len(lines) - 2, 0)


@ray.remote
def run_shard(harness: str, options: list, run_dir: str, index: int, count: int, workers: int):
    out = Path(run_dir) / f"shard-{index}"
    if (out / "run.json").exists():
        command = [harness, "--resume", str(out), "--workers", str(workers)]
    else:
        command = [harness, *options, "--shard", "auto", "--workers", str(workers), "--out", str(out)]
    env = dict(os.environ, RANK=str(index), WORLD_SIZE=str(count))
    done = subprocess.run(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if done.returncode != 0:
        # Raising makes Ray retry the task (retry_exceptions); the retry resumes the folder.
        raise RuntimeError(
            f"shard {index}/{count}: {' '.join(command)} exited with {done.returncode}:\n"
            + done.stdout[-2000:]
        )
    return index


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shards", type=int, required=True, help="number of shards (Ray tasks)")
    parser.add_argument("--cpus-per-shard", type=int, default=1, help="Ray CPUs per task = its --workers")
    parser.add_argument("--run-dir", required=True, help="the run's folder on storage every node sees")
    parser.add_argument("--harness", default=shutil.which("harness") or "harness", help="the harness binary")
    parser.add_argument("--retries", type=int, default=3, help="times Ray retries a failed shard")
    parser.add_argument("--address", default=None, help="Ray cluster address (default: RAY_ADDRESS or a local one)")
    parser.add_argument("options", nargs=argparse.REMAINDER, help="-- then the harness run's options")
    args = parser.parse_args()
    options = args.options[1:] if args.options[:1] == ["--"] else args.options
    if args.shards < 1:
        parser.error("--shards must be at least 1")
    run_dir = Path(args.run_dir).resolve()
    run_dir.mkdir(parents=True, exist_ok=True)

    ray.init(address=args.address, log_to_driver=False)
    task = run_shard.options(num_cpus=args.cpus_per_shard, max_retries=args.retries, retry_exceptions=True)
    pending = {
        task.remote(args.harness, options, str(run_dir), i, args.shards, args.cpus_per_shard): i
        for i in range(args.shards)
    }
    failed = []
    while pending:
        ready, _ = ray.wait(list(pending), timeout=5.0)
        for ref in ready:
            index = pending.pop(ref)
            try:
                ray.get(ref)
                print(f"shard {index}/{args.shards} finished", flush=True)
            except Exception as e:  # the last retry failed too
                failed.append(index)
                print(f"shard {index}/{args.shards} failed after {args.retries} retries: {e}", flush=True)
        episodes = sum(finished_episodes(run_dir / f"shard-{i}") for i in range(args.shards))
        print(f"{args.shards - len(pending)}/{args.shards} shards done, {episodes} episodes finished", flush=True)
    if failed:
        print(f"shards {failed} failed; run this again to finish them (they resume)", file=sys.stderr)
        return 1
    shards = [str(run_dir / f"shard-{i}") for i in range(args.shards)]
    merged = subprocess.run([args.harness, "merge", *shards, "--out", str(run_dir / "merged")])
    return merged.returncode


if __name__ == "__main__":
    sys.exit(main())
