"""Reads a dataset `harness export --format lerobot` wrote with Python's own libraries (pyarrow,
pandas, PyAV, Pillow, numpy) and checks it against the `harness collect` dataset it came from.

    check_lerobot.py LEROBOT_DIR DEMOS_DIR

Checks: info.json's counts and features; frame and episode counts, episode boundaries, the
frame, episode, global and task indices and timestamps; the task strings (tasks.parquet through
pandas, as LeRobot reads it, or tasks.jsonl); state and actions against steps.jsonl (float32);
the frames against the original PNGs (exactly when stored as images; within a tolerance for AV1,
decoded by PyAV at LeRobot's timestamps); every statistic in stats.json and in the per-episode
statistics against a numpy recomputation from the parquet data (and the original frames).
Prints one JSON line of what it measured; exits non-zero on the first failed check.
"""

import glob
import io
import json
import os
import sys

import av
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from PIL import Image

QUANTILES = [("q01", 0.01), ("q10", 0.10), ("q50", 0.50), ("q90", 0.90), ("q99", 0.99)]
ACTION_KEYS = {
    "joint_velocity": "joint_velocity",
    "joint_position": "joint_position",
    "joint_position_delta": "joint_position_delta",
    "ee_delta": "ee_delta",
    "ee_pose": "ee_pose",
}
# AV1 at rav1e's quantizer 100 with 4:2:0 chroma: the bound on the mean absolute error per
# channel value (0..255) and on the PSNR of every frame.
AV1_MEAN_ABS_MAX = 4.0
AV1_PSNR_MIN = 30.0


def fail(message):
    print(f"check_lerobot: {message}", file=sys.stderr)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)


def close(a, b, what, tol=1e-6):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    check(a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}")
    check(np.allclose(a, b, rtol=tol, atol=tol), f"{what}: {a.ravel()[:6]} != {b.ravel()[:6]}")


def same_f32(a, b):
    """Equal within one float32 ulp: the harness parses steps.jsonl's decimals with serde_json,
    which reads a decimal to within an ulp of f64, so a value on a float32 rounding boundary
    may round the other way."""
    a, b = np.asarray(a, dtype=np.float32), np.asarray(b, dtype=np.float32)
    return a.shape == b.shape and bool((np.abs(a - b) <= np.spacing(np.abs(b))).all())


def numeric_stats(values, quantiles):
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 1:
        values = values[:, None]
    out = {
        "min": values.min(axis=0),
        "max": values.max(axis=0),
        "mean": values.mean(axis=0),
        "std": values.std(axis=0),
        "count": np.array([len(values)]),
    }
    if quantiles:
        for name, q in QUANTILES:
            out[name] = np.quantile(values, q, axis=0)
    return out


def image_stats(frames, quantiles):
    """Per channel over every pixel of every frame, on [0, 1], shaped (3, 1, 1)."""
    pixels = np.stack(frames).reshape(-1, 3).astype(np.float64) / 255.0
    out = {k: v.reshape(3, 1, 1) for k, v in numeric_stats(pixels, quantiles).items() if k != "count"}
    out["count"] = np.array([len(frames)])
    return out


def compare_stats(recorded, expected, what):
    for key, value in expected.items():
        check(key in recorded, f"{what}: no {key}")
        close(recorded[key], value, f"{what}/{key}", tol=1e-5)


def main():
    root, demos = sys.argv[1], sys.argv[2]
    info = json.load(open(os.path.join(root, "meta/info.json")))
    manifest = json.load(open(os.path.join(demos, "manifest.json")))
    version = info["codebase_version"]
    check(version in ("v3.0", "v2.1"), f"codebase_version {version}")
    v3 = version == "v3.0"
    fps = info["fps"]
    check(isinstance(fps, int) and fps == round(1 / manifest["control_dt"]), f"fps {fps}")
    features = info["features"]
    cameras = manifest["cameras"]
    harness_meta = json.load(open(os.path.join(root, "meta/harness.json")))
    mode = harness_meta["action_mode"]
    episodes = manifest["episodes"]
    steps = []
    for e in episodes:
        with open(os.path.join(demos, e["dir"], "steps.jsonl")) as f:
            steps.append([json.loads(line) for line in f if line.strip()])
    total_frames = sum(len(s) for s in steps)
    check(info["total_episodes"] == len(episodes), "total_episodes")
    check(info["total_frames"] == total_frames, f"total_frames {info['total_frames']} != {total_frames}")
    for key in ["observation.state", "action", "timestamp", "frame_index", "episode_index", "index", "task_index"]:
        check(key in features, f"feature {key} missing")
    check(features["observation.state"]["shape"] == [8], "state shape")
    check(features["harness.tcp_pose"]["shape"] == [7], "TCP shape")
    video = features[f"observation.images.{cameras[0]}"]["dtype"]
    check(video in ("video", "image"), f"image dtype {video}")
    check((info["video_path"] is None) == (video == "image"), "video_path")

    # The frames table: every data file, in path order.
    files = sorted(glob.glob(os.path.join(root, "data/*/*.parquet")))
    check(files, "no data files")
    tables = {f: pq.read_table(f) for f in files}
    data = {}
    for f, t in tables.items():
        for name in t.column_names:
            data.setdefault(name, []).extend(t.column(name).to_pylist())
    check(len(data["index"]) == total_frames, f"{len(data['index'])} rows for {total_frames} frames")
    check(data["index"] == list(range(total_frames)), "index is not 0..N-1 in order")
    ep_index = np.array(data["episode_index"])
    frame_index = np.array(data["frame_index"])
    timestamps = np.array(data["timestamp"], dtype=np.float32)
    state = np.array(data["observation.state"], dtype=np.float32)
    tcp = np.array(data["harness.tcp_pose"], dtype=np.float32)
    action = np.array(data["action"], dtype=np.float32)
    check(state.shape == (total_frames, 8), f"state {state.shape}")
    check(pq.read_schema(files[0]).field("timestamp").type == "float", "timestamp is float32")

    # Tasks as LeRobot reads them.
    if v3:
        tasks_df = pd.read_parquet(os.path.join(root, "meta/tasks.parquet"))
        tasks = {int(row.task_index): task for task, row in tasks_df.iterrows()}
        for e in episodes:
            check(e["instruction"] in tasks_df.index, f"task {e['instruction']!r} is not in the index")
    else:
        with open(os.path.join(root, "meta/tasks.jsonl")) as f:
            tasks = {t["task_index"]: t["task"] for t in map(json.loads, f)}
    check(len(tasks) == info["total_tasks"], "total_tasks")

    # The episode index.
    if v3:
        ep_rows = pq.read_table(os.path.join(root, "meta/episodes/chunk-000/file-000.parquet")).to_pylist()
    else:
        with open(os.path.join(root, "meta/episodes.jsonl")) as f:
            ep_rows = [json.loads(line) for line in f]
        with open(os.path.join(root, "meta/episodes_stats.jsonl")) as f:
            ep_stats = {s["episode_index"]: s["stats"] for s in map(json.loads, f)}
    check(len(ep_rows) == len(episodes), "episode rows")

    start = 0
    worst = {"mean_abs": 0.0, "max_abs": 0, "psnr_min": float("inf")}
    video_frames_checked = 0
    for i, (e, s, row) in enumerate(zip(episodes, steps, ep_rows)):
        n = len(s)
        rows = slice(start, start + n)
        check(row["episode_index"] == i and row["length"] == n, f"episode {i} row {row}")
        check(row["tasks"] == [e["instruction"]], f"episode {i} tasks {row['tasks']}")
        check((ep_index[rows] == i).all(), f"episode {i}: episode_index")
        check((frame_index[rows] == np.arange(n)).all(), f"episode {i}: frame_index")
        close(timestamps[rows], (np.arange(n) / fps).astype(np.float32), f"episode {i} timestamps", tol=0)
        check(all(tasks[t] == e["instruction"] for t in data["task_index"][rows]), f"episode {i}: task_index")
        expected_state = np.array(
            [st["state"]["joints"] + [st["state"]["gripper_opening"]] for st in s], dtype=np.float32
        )
        check(same_f32(state[rows], expected_state), f"episode {i}: observation.state")
        expected_tcp = np.array([st["state"]["tcp_pose"] for st in s], dtype=np.float32)
        check(same_f32(tcp[rows], expected_tcp), f"episode {i}: harness.tcp_pose")
        expected_action = np.array([st[ACTION_KEYS[mode]] for st in s], dtype=np.float32)
        check(same_f32(action[rows], expected_action), f"episode {i}: action ({mode})")
        if v3:
            check(row["dataset_from_index"] == start and row["dataset_to_index"] == start + n, f"episode {i} range")
            data_file = os.path.join(
                root, f"data/chunk-{row['data/chunk_index']:03d}/file-{row['data/file_index']:03d}.parquet"
            )
            check(i in tables[data_file].column("episode_index").to_pylist(), f"episode {i} not in {data_file}")
        originals = {}
        for camera in cameras:
            originals[camera] = [
                np.array(Image.open(os.path.join(demos, e["dir"], camera, f"{st['step']:06d}.png")).convert("RGB"))
                for st in s
            ]
        # Frames.
        for camera in cameras:
            key = f"observation.images.{camera}"
            if video == "image":
                stored = [np.array(Image.open(io.BytesIO(cell["bytes"])).convert("RGB")) for cell in data[key][rows]]
                for k, (a, b) in enumerate(zip(stored, originals[camera])):
                    check((a == b).all(), f"episode {i} {camera} frame {k} differs from its PNG")
                continue
            if v3:
                path = os.path.join(
                    root,
                    f"videos/{key}/chunk-{row[f'videos/{key}/chunk_index']:03d}/"
                    f"file-{row[f'videos/{key}/file_index']:03d}.mp4",
                )
                offset = row[f"videos/{key}/from_timestamp"]
                check(abs(row[f"videos/{key}/to_timestamp"] - offset - n / fps) < 1e-9, f"episode {i} {key} span")
            else:
                path = os.path.join(root, f"videos/chunk-{i // 1000:03d}/{key}/episode_{i:06d}.mp4")
                offset = 0.0
            wanted = {round((offset + k / fps) * 1e4): k for k in range(n)}
            decoded = {}
            with av.open(path) as container:
                stream = container.streams.video[0]
                check(stream.codec_context.name in ("av1", "libdav1d", "libaom-av1"), f"codec {stream.codec_context.name}")
                for frame in container.decode(stream):
                    t = round(frame.time * 1e4)
                    # LeRobot's tolerance: a frame within 1e-4 s of the row's timestamp.
                    for dt in (-1, 0, 1):
                        if t + dt in wanted:
                            decoded[wanted[t + dt]] = frame.to_ndarray(format="rgb24")
            check(len(decoded) == n, f"episode {i} {key}: {len(decoded)} of {n} frames at their timestamps")
            for k in range(n):
                a, b = decoded[k].astype(np.int32), originals[camera][k].astype(np.int32)
                err = np.abs(a - b)
                mse = float((err**2).mean())
                psnr = 10 * np.log10(255**2 / mse) if mse > 0 else float("inf")
                worst["mean_abs"] = max(worst["mean_abs"], float(err.mean()))
                worst["max_abs"] = max(worst["max_abs"], int(err.max()))
                worst["psnr_min"] = min(worst["psnr_min"], psnr)
                video_frames_checked += 1
        # Per-episode statistics.
        expected = {
            "observation.state": numeric_stats(state[rows], v3),
            "harness.tcp_pose": numeric_stats(tcp[rows], v3),
            "action": numeric_stats(action[rows], v3),
            "timestamp": numeric_stats(timestamps[rows], v3),
            "frame_index": numeric_stats(frame_index[rows], v3),
            "episode_index": numeric_stats(ep_index[rows], v3),
            "index": numeric_stats(np.array(data["index"][rows]), v3),
            "task_index": numeric_stats(np.array(data["task_index"][rows]), v3),
        }
        for camera in cameras:
            expected[f"observation.images.{camera}"] = image_stats(originals[camera], v3)
        for feature, stats in expected.items():
            if v3:
                recorded = {k: row[f"stats/{feature}/{k}"] for k in stats}
            else:
                recorded = ep_stats[i][feature]
            compare_stats(recorded, stats, f"episode {i} stats/{feature}")
        start += n

    if video == "video":
        check(worst["mean_abs"] <= AV1_MEAN_ABS_MAX, f"AV1 mean absolute error {worst['mean_abs']:.2f}")
        check(worst["psnr_min"] >= AV1_PSNR_MIN, f"AV1 PSNR {worst['psnr_min']:.1f} dB")

    # The dataset's statistics.
    recorded = json.load(open(os.path.join(root, "meta/stats.json")))
    expected = {
        "observation.state": numeric_stats(state, v3),
        "harness.tcp_pose": numeric_stats(tcp, v3),
        "action": numeric_stats(action, v3),
        "timestamp": numeric_stats(timestamps, v3),
        "frame_index": numeric_stats(frame_index, v3),
        "episode_index": numeric_stats(ep_index, v3),
        "index": numeric_stats(np.array(data["index"]), v3),
        "task_index": numeric_stats(np.array(data["task_index"]), v3),
    }
    for feature, stats in expected.items():
        compare_stats(recorded[feature], stats, f"stats.json/{feature}")
    for camera in cameras:
        frames = []
        for e, s in zip(episodes, steps):
            frames += [
                np.array(Image.open(os.path.join(demos, e["dir"], camera, f"{st['step']:06d}.png")).convert("RGB"))
                for st in s
            ]
        compare_stats(recorded[f"observation.images.{camera}"], image_stats(frames, v3), f"stats.json/{camera}")

    print(json.dumps({
        "version": version,
        "storage": video,
        "episodes": len(episodes),
        "frames": total_frames,
        "video_frames_checked": video_frames_checked,
        "av1_worst_mean_abs": worst["mean_abs"] if video_frames_checked else None,
        "av1_worst_max_abs": worst["max_abs"] if video_frames_checked else None,
        "av1_worst_psnr_db": worst["psnr_min"] if video_frames_checked else None,
    }))


if __name__ == "__main__":
    main()
