"""Reads a harness recording with the official `mcap` package (PyPI) and checks what Foxglove needs:
images decode as PNGs of the recorded size, transforms and actions parse, the metadata is there.
Usage: python read_mcap.py FILE.mcap EXPECTED_STEPS IMAGE_SIZE"""

import base64
import json
import struct
import sys

from mcap.reader import make_reader


def png_size(data: bytes):
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def main(path: str, steps: int, size: int) -> None:
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "episode" in metadata, f"no episode metadata: {metadata}"
        assert metadata["episode"]["steps"] == str(steps), metadata["episode"]
        last = {}
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            assert message.log_time >= last.get(topic, 0), f"{topic}: time goes back"
            last[topic] = message.log_time
            body = json.loads(message.data)
            if schema.name == "foxglove.CompressedImage":
                assert body["format"] == "png"
                assert png_size(base64.b64decode(body["data"])) == (size, size)
            elif schema.name == "foxglove.FrameTransforms":
                frames = {t["child_frame_id"] for t in body["transforms"]}
                assert "panda_link0" in frames and "camera_front" in frames, frames
                for t in body["transforms"]:
                    q = t["rotation"]
                    norm = q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2
                    assert abs(norm - 1.0) < 1e-6, t
            elif schema.name == "harness.Action":
                assert len(body["values"]) in (7, 8), body
    for topic in ["/tf", "/camera/front/image", "/camera/wrist/image", "/policy/action"]:
        assert counts.get(topic) == steps, f"{topic}: {counts.get(topic)} messages, {steps} steps"
    print(f"ok: {path}: {counts}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
