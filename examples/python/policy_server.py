"""A minimal openpi-protocol policy server: the template for putting a PyTorch policy (the official
MinD code, for instance) behind `harness --policy remote`.

    pip install openpi-client websockets
    python examples/python/policy_server.py --port 8000 --action-dim 7
    cargo run --release -p harness -- --task unplug_charger --policy remote --policy-url ws://127.0.0.1:8000

The wire format is openpi's (`openpi/serving/websocket_policy_server.py`): after the websocket
upgrade the server sends one binary frame with msgpack(metadata); then each binary frame from the
client is msgpack(observation) and is answered by one binary frame msgpack({"actions": ...}). numpy
arrays travel as openpi_client.msgpack_numpy encodes them. An exception is sent as a text frame
(the traceback) and the connection is closed with code 1011. GET /healthz answers "OK".

Replace `HoldStill.infer` with your model: `obs["observation/image"]` and
`obs["observation/wrist_image"]` are uint8 HWC arrays, `obs["observation/state"]` is float32 [8]
(seven joints in rad, the finger opening in m), `obs["prompt"]` the instruction.
"""

import argparse
import http
import time
import traceback

import numpy as np
from openpi_client import msgpack_numpy
from websockets.sync.server import serve


class HoldStill:
    """A stand-in policy: a chunk of zero motions with the gripper open (ee_delta: 6 zeros + 1)."""

    def __init__(self, action_dim: int, horizon: int):
        self.action_dim, self.horizon = action_dim, horizon

    def infer(self, obs: dict) -> dict:
        for key in ("observation/image", "observation/state", "prompt"):
            if key not in obs:
                raise KeyError(f"the observation has no {key!r}")
        image = obs["observation/image"]
        assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3, image.shape
        actions = np.zeros((self.horizon, self.action_dim), dtype=np.float32)
        actions[:, -1] = 1.0
        return {"actions": actions}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--action-dim", type=int, default=7)
    parser.add_argument("--horizon", type=int, default=10)
    args = parser.parse_args()
    policy = HoldStill(args.action_dim, args.horizon)
    packer = msgpack_numpy.Packer()

    def health(connection, request):
        if request.path == "/healthz":
            return connection.respond(http.HTTPStatus.OK, "OK\n")
        return None

    def handler(websocket):
        websocket.send(packer.pack({"server": "examples/python/policy_server.py"}))
        while True:
            try:
                obs = msgpack_numpy.unpackb(websocket.recv())
                began = time.monotonic()
                result = policy.infer(obs)
                result["server_timing"] = {"infer_ms": 1e3 * (time.monotonic() - began)}
                websocket.send(packer.pack(result))
            except Exception as error:  # openpi's convention: the traceback, then close 1011
                if type(error).__name__ == "ConnectionClosedOK":
                    return
                websocket.send(traceback.format_exc())
                websocket.close(code=1011, reason="internal error")
                return

    with serve(handler, args.host, args.port, compression=None, max_size=None,
               process_request=health) as server:
        print(f"serving on ws://{args.host}:{args.port}", flush=True)
        server.serve_forever()


if __name__ == "__main__":
    main()
