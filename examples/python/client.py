"""A Python client of `harness serve`, with openpi-client's WebsocketClientPolicy:

    cargo run --release -p harness -- serve --policy mind --random-init --port 8000
    python examples/python/client.py --port 8000

It sends one two-camera 128x128 observation and prints the action chunk's shape and the round trip.
"""

import argparse
import json
import time

import numpy as np
from openpi_client.websocket_client_policy import WebsocketClientPolicy


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--calls", type=int, default=5)
    args = parser.parse_args()
    client = WebsocketClientPolicy(host=args.host, port=args.port)
    rng = np.random.default_rng(0)
    obs = {
        "observation/image": rng.integers(0, 255, (128, 128, 3), dtype=np.uint8),
        "observation/wrist_image": rng.integers(0, 255, (128, 128, 3), dtype=np.uint8),
        "observation/state": np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.08], np.float32),
        "prompt": "close the lid on the box",
    }
    times = []
    for i in range(args.calls):
        obs["episode/seed"] = i  # a new episode each call: MinD plans afresh
        began = time.perf_counter()
        result = client.infer(obs)
        times.append(1e3 * (time.perf_counter() - began))
    actions = result["actions"]
    print(json.dumps({
        "metadata": client.get_server_metadata(),
        "actions_shape": list(actions.shape),
        "actions_dtype": str(actions.dtype),
        "finite": bool(np.isfinite(actions).all()),
        "round_trip_ms": sorted(times)[len(times) // 2],
    }))


if __name__ == "__main__":
    main()
