"""HiDiff-Policy's DiT in PyTorch, layer for layer as policy/mind/src/dit.rs, timed the way
`harness bench policy` times it: one action chunk = `ddim_steps` forward passes of a batch of 2
(classifier-free guidance's conditional and unconditional rows), on the CPU.

    python3 -m venv /tmp/torchenv && /tmp/torchenv/bin/pip install torch numpy
    /tmp/torchenv/bin/python scripts/bench_dit_torch.py --config small --threads 2

Compare with `harness bench policy --config small` (its HiDiff-Policy row) on the same machine.
"""

import argparse
import json
import math
import statistics
import time

import torch
from torch import nn

CONFIGS = {
    # depth, hidden, heads; text width (the condition is 15 state features + the pooled text)
    "tiny": (4, 128, 4, 64),
    "small": (6, 384, 4, 256),
    "base": (12, 768, 12, 256),
}


def plain_ln(x):
    return nn.functional.layer_norm(x, x.shape[-1:], eps=1e-6)


class Attention(nn.Module):
    def __init__(self, dim, heads):
        super().__init__()
        self.q, self.k, self.v, self.o = (nn.Linear(dim, dim) for _ in range(4))
        self.heads = heads

    def forward(self, x, ctx):
        b, lq, d = x.shape
        lk = ctx.shape[1]
        h, dh = self.heads, d // self.heads
        q = self.q(x).view(b, lq, h, dh).transpose(1, 2)
        k = self.k(ctx).view(b, lk, h, dh).transpose(1, 2)
        v = self.v(ctx).view(b, lk, h, dh).transpose(1, 2)
        a = torch.softmax(q @ k.transpose(2, 3) / math.sqrt(dh), dim=-1) @ v
        return self.o(a.transpose(1, 2).reshape(b, lq, d))


class Block(nn.Module):
    def __init__(self, dim, heads):
        super().__init__()
        self.attn, self.cross = Attention(dim, heads), Attention(dim, heads)
        self.gate = nn.Parameter(torch.ones(1))
        self.fc1, self.fc2 = nn.Linear(dim, 4 * dim), nn.Linear(4 * dim, dim)

    def forward(self, x, video):
        n = plain_ln(x)
        x = x + self.attn(n, n)
        x = x + torch.tanh(self.gate) * self.cross(plain_ln(x), video)
        return x + self.fc2(nn.functional.gelu(self.fc1(plain_ln(x)), approximate="tanh"))


class Dit(nn.Module):
    def __init__(self, depth, hidden, heads, cond_dim, chunk=16, action_dim=7):
        super().__init__()
        self.x_embed = nn.Linear(action_dim, hidden)
        self.t1, self.t2 = nn.Linear(256, hidden), nn.Linear(hidden, hidden)
        self.c_embed = nn.Linear(cond_dim, hidden)
        self.pos = nn.Parameter(torch.randn(1, chunk + 1, hidden) * 0.02)
        self.blocks = nn.ModuleList(Block(hidden, heads) for _ in range(depth))
        self.arm, self.gripper = nn.Linear(hidden, action_dim - 1), nn.Linear(hidden, 1)

    def forward(self, x, t, cond, video):
        half = 128
        freqs = torch.exp(-math.log(10000) * torch.arange(half) / half)
        angles = t[:, None] * freqs[None]
        temb = torch.cat([torch.cos(angles), torch.sin(angles)], dim=-1)
        token = self.t2(nn.functional.silu(self.t1(temb))) + self.c_embed(cond)
        h = torch.cat([token[:, None], self.x_embed(x)], dim=1) + self.pos
        for block in self.blocks:
            h = block(h, video)
        h = plain_ln(h[:, 1:])
        return torch.cat([self.arm(h), self.gripper(h)], dim=-1)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--config", default="small", choices=CONFIGS)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--calls", type=int, default=10)
    parser.add_argument("--ddim-steps", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    depth, hidden, heads, text = CONFIGS[args.config]
    model = Dit(depth, hidden, heads, 15 + text).eval()
    params = sum(p.numel() for p in model.parameters())
    x = torch.randn(2, 16, 7)
    cond, video = torch.randn(2, 15 + text), torch.randn(2, 4, hidden)
    samples = []
    with torch.inference_mode():
        for i in range(args.calls + 2):
            began = time.perf_counter()
            for step in range(args.ddim_steps):
                t = torch.full((2,), float(99 - 10 * step))
                eps = model(x, t, cond, video)
                x = x - 0.01 * eps  # the DDIM update's cost is negligible next to the network
            if i >= 2:
                samples.append(1e3 * (time.perf_counter() - began))
    print(json.dumps({
        "framework": f"torch {torch.__version__}",
        "config": args.config,
        "threads": args.threads,
        "dit_parameters": params,
        "chunk_ms_median": statistics.median(samples),
        "chunk_ms_min": min(samples),
        "ddim_steps": args.ddim_steps,
        "batch": 2,
    }))


if __name__ == "__main__":
    main()
