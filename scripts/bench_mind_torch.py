"""MinD's five networks in PyTorch, layer for layer as policy/mind/src/ (layers.rs, autoencoder.rs,
unet.rs, text.rs, matcher.rs, dit.rs), timed exactly as `harness bench policy --networks` times
them: the same shapes (read from the harness report's `config`), the same inference calls, and the
same training step (forward, backward, AdamW with weight decay 1e-4 and gradient norm clipped to 1,
loss = mean square of the output or the autoencoder's reconstruction error).

    python3 -m venv /tmp/torchenv && /tmp/torchenv/bin/pip install torch numpy
    scripts/bench_mind_vs_torch.sh tiny 2        # both frameworks, one after the other

or by hand:

    RAYON_NUM_THREADS=2 target/release/harness bench policy --networks --json --config small > small.json
    /tmp/torchenv/bin/python scripts/bench_mind_torch.py --report small.json --threads 2

It prints a JSON object with both frameworks' medians and the burn/PyTorch ratio per network, and
the work PyTorch's FLOP counter counts (GFLOP per call and per training step, the rate each
framework reaches, GFLOP per co-training sample). `--work-only` counts without timing, from any
config (a checkpoint's config.json): the input of scripts/estimate_gpu_training.py.
"""

import argparse
import json
import math
import statistics
import time

import torch
from torch import nn
from torch.nn import functional as F
from torch.utils.flop_counter import FlopCounterMode

STATE_DIM = 15
VOCABULARY = 49408


def norm_groups(channels):
    return next(g for g in (32, 16, 8, 4, 2, 1) if channels % g == 0)


def group_norm(channels):
    return nn.GroupNorm(norm_groups(channels), channels, eps=1e-5)


def conv3x3(c_in, c_out, stride=1):
    return nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1)


def plain_ln(x):
    return F.layer_norm(x, x.shape[-1:], eps=1e-6)


def sinusoidal(t, dim):
    half = dim // 2
    freqs = torch.exp(-math.log(10000) * torch.arange(half) / half)
    angles = t[:, None] * freqs[None]
    out = torch.cat([torch.cos(angles), torch.sin(angles)], dim=-1)
    if dim > 2 * half:
        out = torch.cat([out, torch.zeros(t.shape[0], dim - 2 * half)], dim=-1)
    return out


class Attention(nn.Module):
    def __init__(self, dim, context_dim, heads):
        super().__init__()
        self.q, self.o = nn.Linear(dim, dim), nn.Linear(dim, dim)
        self.k, self.v = nn.Linear(context_dim, dim), nn.Linear(context_dim, dim)
        self.heads = heads

    def forward(self, x, ctx, bias=None):
        b, lq, d = x.shape
        lk = ctx.shape[1]
        h, dh = self.heads, d // self.heads
        q = self.q(x).view(b, lq, h, dh).transpose(1, 2)
        k = self.k(ctx).view(b, lk, h, dh).transpose(1, 2)
        v = self.v(ctx).view(b, lk, h, dh).transpose(1, 2)
        scores = q @ k.transpose(2, 3) * (1.0 / math.sqrt(dh))
        if bias is not None:
            scores = scores + bias
        a = torch.softmax(scores, dim=-1) @ v
        return self.o(a.transpose(1, 2).reshape(b, lq, d))


class Mlp(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(dim, hidden), nn.Linear(hidden, dim)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x), approximate="tanh"))


class TransformerLayer(nn.Module):
    def __init__(self, dim, heads):
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attention, self.mlp = Attention(dim, dim, heads), Mlp(dim, 4 * dim)

    def forward(self, x, bias=None):
        n = self.norm1(x)
        x = x + self.attention(n, n, bias)
        return x + self.mlp(self.norm2(x))


class TimestepEmbedder(nn.Module):
    def __init__(self, frequencies, dim):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(frequencies, dim), nn.Linear(dim, dim)
        self.frequencies = frequencies

    def forward(self, t):
        return self.fc2(F.silu(self.fc1(sinusoidal(t, self.frequencies))))


class ResBlock(nn.Module):
    def __init__(self, c_in, c_out, time_dim=None):
        super().__init__()
        self.norm1, self.conv1 = group_norm(c_in), conv3x3(c_in, c_out)
        self.time = nn.Linear(time_dim, c_out) if time_dim else None
        self.norm2, self.conv2 = group_norm(c_out), conv3x3(c_out, c_out)
        self.skip = nn.Conv2d(c_in, c_out, 1) if c_in != c_out else None

    def forward(self, x, time=None):
        h = self.conv1(F.silu(self.norm1(x)))
        if self.time is not None and time is not None:
            h = h + self.time(F.silu(time))[:, :, None, None]
        h = self.conv2(F.silu(self.norm2(h)))
        return (self.skip(x) if self.skip is not None else x) + h


class Autoencoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        widths = [m * c["base_channels"] for m in c["channel_mult"]]
        last, rb, lat = len(widths) - 1, c["res_blocks"], c["latent_channels"]
        self.scale = c["scale_factor"]
        self.conv_in = conv3x3(3, c["base_channels"])
        self.down = nn.ModuleList()
        ch = c["base_channels"]
        for level, w in enumerate(widths):
            blocks = nn.ModuleList(ResBlock(ch if i == 0 else w, w) for i in range(rb))
            ch = w
            self.down.append(nn.ModuleDict({"blocks": blocks, **({"resample": conv3x3(w, w, 2)} if level != last else {})}))
        top = widths[last]
        self.e_middle, self.e_norm, self.e_out = ResBlock(top, top), group_norm(top), conv3x3(top, 2 * lat)
        self.d_in, self.d_middle = conv3x3(lat, top), ResBlock(top, top)
        self.up = nn.ModuleList()
        ch = top
        for level in reversed(range(len(widths))):
            w = widths[level]
            blocks = nn.ModuleList(ResBlock(ch if i == 0 else w, w) for i in range(rb + 1))
            ch = w
            self.up.append(nn.ModuleDict({"blocks": blocks, **({"resample": conv3x3(w, w)} if level != 0 else {})}))
        self.d_norm, self.d_out = group_norm(widths[0]), conv3x3(widths[0], 3)

    def encode(self, x):
        x = self.conv_in(x)
        for level in self.down:
            for block in level["blocks"]:
                x = block(x)
            if "resample" in level:
                x = level["resample"](x)
        moments = self.e_out(F.silu(self.e_norm(self.e_middle(x))))
        mean, logvar = moments.chunk(2, dim=1)
        logvar.clamp(-30.0, 20.0)
        return mean * self.scale

    def decode(self, z):
        x = self.d_middle(self.d_in(z / self.scale))
        for level in self.up:
            for block in level["blocks"]:
                x = block(x)
            if "resample" in level:
                x = level["resample"](F.interpolate(x, scale_factor=2.0, mode="nearest"))
        return self.d_out(F.silu(self.d_norm(x)))


class SpatialTransformer(nn.Module):
    def __init__(self, channels, heads, context_dim):
        super().__init__()
        self.norm = group_norm(channels)
        self.norm1, self.norm2, self.norm3 = (nn.LayerNorm(channels) for _ in range(3))
        self.self_attention = Attention(channels, channels, heads)
        self.cross_attention = Attention(channels, context_dim, heads)
        self.mlp = Mlp(channels, 4 * channels)

    def forward(self, x, context):
        n, c, h, w = x.shape
        tokens = self.norm(x).reshape(n, c, h * w).transpose(1, 2)
        normed = self.norm1(tokens)
        t = tokens + self.self_attention(normed, normed)
        t = t + self.cross_attention(self.norm2(t), context)
        t = t + self.mlp(self.norm3(t))
        return x + t.transpose(1, 2).reshape(n, c, h, w)


class TemporalAttention(nn.Module):
    def __init__(self, channels, heads):
        super().__init__()
        self.norm, self.attention = nn.LayerNorm(channels), Attention(channels, channels, heads)

    def forward(self, x, frames):
        n, c, h, w = x.shape
        b = n // frames
        seq = x.reshape(b, frames, c, h * w).permute(0, 3, 1, 2).reshape(b * h * w, frames, c)
        normed = self.norm(seq)
        out = self.attention(normed, normed)
        out = out.reshape(b, h * w, frames, c).permute(0, 2, 3, 1).reshape(n, c, h, w)
        return x + out


class UnetBlock(nn.Module):
    def __init__(self, u, c_in, c_out, time_dim, attention, context_dim):
        super().__init__()
        heads = max(c_out // u["head_channels"], 1)
        self.res = ResBlock(c_in, c_out, time_dim)
        self.temporal_conv = nn.Conv3d(c_out, c_out, (3, 1, 1), padding=(1, 0, 0)) if u["temporal_conv"] else None
        self.spatial = SpatialTransformer(c_out, heads, context_dim) if attention else None
        self.temporal = TemporalAttention(c_out, heads) if attention and u["temporal_attention"] else None

    def forward(self, x, time, context, frames):
        x = self.res(x, time)
        if self.temporal_conv is not None:
            n, c, h, w = x.shape
            video = x.reshape(n // frames, frames, c, h, w).transpose(1, 2)
            x = x + self.temporal_conv(video).transpose(1, 2).reshape(n, c, h, w)
        if self.spatial is not None:
            x = self.spatial(x, context)
        if self.temporal is not None:
            x = self.temporal(x, frames)
        return x


class Unet(nn.Module):
    def __init__(self, u, latent_channels, context_dim):
        super().__init__()
        mc = u["model_channels"]
        time_dim, levels, rb = 4 * mc, len(u["channel_mult"]), u["res_blocks"]
        attends = lambda level: (1 << level) in u["attention_resolutions"]
        block = lambda ci, co, level: UnetBlock(u, ci, co, time_dim, attends(level), context_dim)
        self.down, self.downsamples = nn.ModuleList(), nn.ModuleList()
        skips, c = [mc], mc
        for level, mult in enumerate(u["channel_mult"]):
            w = mc * mult
            for _ in range(rb):
                self.down.append(block(c, w, level))
                c = w
                skips.append(c)
            if level + 1 < levels:
                self.downsamples.append(conv3x3(c, c, 2))
                skips.append(c)
        self.middle = nn.ModuleList([block(c, c, levels - 1), UnetBlock(u, c, c, time_dim, False, context_dim)])
        self.up, self.upsamples = nn.ModuleList(), nn.ModuleList()
        for level in reversed(range(levels)):
            w = mc * u["channel_mult"][level]
            for _ in range(rb + 1):
                self.up.append(block(c + skips.pop(), w, level))
                c = w
            if level > 0:
                self.upsamples.append(conv3x3(c, c))
        self.time = TimestepEmbedder(mc, time_dim)
        self.conv_in = conv3x3(2 * latent_channels, mc)
        self.norm_out, self.conv_out = group_norm(c), conv3x3(c, latent_channels)
        self.levels, self.res_blocks = levels, rb

    def forward(self, x, t, context):
        b, c2, frames, h, w = x.shape
        n = b * frames
        time = self.time(t)[:, None].repeat(1, frames, 1).reshape(n, -1)
        l, dc = context.shape[1:]
        context = context[:, None].repeat(1, frames, 1, 1).reshape(n, l, dc)
        x = x.transpose(1, 2).reshape(n, c2, h, w)
        h_ = self.conv_in(x)
        skips = [h_]
        blocks = iter(self.down)
        for level in range(self.levels):
            for _ in range(self.res_blocks):
                h_ = next(blocks)(h_, time, context, frames)
                skips.append(h_)
            if level + 1 < self.levels:
                h_ = self.downsamples[level](h_)
                skips.append(h_)
        for block in self.middle:
            h_ = block(h_, time, context, frames)
        blocks, upsamples = iter(self.up), iter(self.upsamples)
        for level in reversed(range(self.levels)):
            for _ in range(self.res_blocks + 1):
                h_ = next(blocks)(torch.cat([h_, skips.pop()], dim=1), time, context, frames)
            if level > 0:
                h_ = next(upsamples)(F.interpolate(h_, scale_factor=2.0, mode="nearest"))
        out = self.conv_out(F.silu(self.norm_out(h_)))
        return out.reshape(b, frames, out.shape[1], h, w).transpose(1, 2)


class TextEncoder(nn.Module):
    def __init__(self, t):
        super().__init__()
        self.token_embedding = nn.Embedding(VOCABULARY, t["width"])
        self.position = nn.Parameter(torch.randn(t["context_length"], t["width"]) * 0.02)
        self.layers = nn.ModuleList(TransformerLayer(t["width"], t["heads"]) for _ in range(t["layers"]))
        self.final_norm = nn.LayerNorm(t["width"])
        self.projection = nn.Linear(t["width"], t["context_dim"])
        l = t["context_length"]
        self.register_buffer("mask", torch.triu(torch.full((l, l), -1e9), diagonal=1))

    def forward(self, ids, ends):
        x = self.token_embedding(ids) + self.position
        for layer in self.layers:
            x = layer(x, self.mask)
        x = self.final_norm(x)
        pooled = torch.cat([x[i : i + 1, e] for i, e in enumerate(ends)], dim=0)
        return self.projection(x), pooled


class DiffMatcher(nn.Module):
    def __init__(self, m, frame_features, frames, out_dim, train_steps):
        super().__init__()
        h = m["hidden_dim"]
        heads = max(out_dim // 64, 1)
        heads = heads if out_dim % heads == 0 else 1
        self.fc1, self.fc2 = nn.Linear(frame_features, m["embed_dim"]), nn.Linear(m["embed_dim"], h)
        self.position = nn.Parameter(torch.randn(1, frames, h) * 0.02)
        self.time_embedding, self.time_fc = nn.Embedding(train_steps, h), nn.Linear(h, h)
        self.layers = nn.ModuleList(TransformerLayer(h, m["heads"]) for _ in range(m["layers"]))
        self.query_tokens = m["query_tokens"]
        if self.query_tokens:
            self.queries = nn.Parameter(torch.randn(1, m["tokens"], out_dim) * 0.02)
            self.query_projection = nn.Linear(out_dim, out_dim)
            self.cross_attention = Attention(out_dim, h, heads)
        else:
            self.frame_projection = nn.Linear(h, out_dim)

    def forward(self, latents, steps):
        b, c, t, h, w = latents.shape
        x = self.fc2(F.relu(self.fc1(latents.transpose(1, 2).reshape(b, t, c * h * w))))
        time = self.time_fc(F.relu(self.time_embedding(steps[:, None])))
        x = x + self.position + time
        for layer in self.layers:
            x = layer(x)
        if self.query_tokens:
            q = self.query_projection(self.queries).repeat(b, 1, 1)
            tokens = self.cross_attention(q, x)
        else:
            tokens = self.frame_projection(x)
        centred = tokens - tokens.mean(dim=2, keepdim=True)
        return centred / (centred.pow(2).mean(dim=2, keepdim=True) + 1e-5).sqrt()


class DitBlock(nn.Module):
    def __init__(self, d):
        super().__init__()
        h = d["hidden"]
        self.attention, self.cross_attention = Attention(h, h, d["heads"]), Attention(h, h, d["heads"])
        self.gate = nn.Parameter(torch.ones(1))
        self.mlp = Mlp(h, d["mlp_ratio"] * h)

    def forward(self, x, video):
        n = plain_ln(x)
        x = x + self.attention(n, n)
        x = x + self.cross_attention(plain_ln(x), video) * torch.tanh(self.gate)
        return x + self.mlp(plain_ln(x))


class Dit(nn.Module):
    def __init__(self, d, action_dim, condition_dim):
        super().__init__()
        h = d["hidden"]
        self.action_embedder = nn.Linear(action_dim, h)
        self.time_embedder = TimestepEmbedder(256, h)
        self.condition_embedder = nn.Linear(condition_dim, h)
        self.null_condition = nn.Parameter(torch.randn(1, condition_dim) * 0.02)
        self.position = nn.Parameter(torch.randn(1, d["chunk"] + 1, h) * 0.02)
        self.blocks = nn.ModuleList(DitBlock(d) for _ in range(d["depth"]))
        separate = d["separate_gripper_head"]
        self.action_head = nn.Linear(h, action_dim - 1 if separate else action_dim)
        self.gripper_head = nn.Linear(h, 1) if separate else None

    def forward(self, actions, t, condition, video):
        token = self.time_embedder(t) + self.condition_embedder(condition)
        x = torch.cat([token[:, None], self.action_embedder(actions)], dim=1) + self.position
        for block in self.blocks:
            x = block(x, video)
        x = plain_ln(x[:, 1:])
        if self.gripper_head is None:
            return self.action_head(x)
        return torch.cat([self.action_head(x), self.gripper_head(x)], dim=2)


def pattern(*shape):
    """The harness's input pattern (content does not change the work)."""
    n = math.prod(shape)
    i = torch.arange(n, dtype=torch.int64)
    return ((i * 7919 % 2003).float() / 1001.0 - 1.0).reshape(shape)


def timing(calls, warmup, f):
    for _ in range(warmup):
        f()
    samples = []
    for _ in range(calls):
        began = time.perf_counter()
        f()
        samples.append(1e3 * (time.perf_counter() - began))
    return {"median_ms": statistics.median(samples), "min_ms": min(samples), "max_ms": max(samples)}


def train_timing(module, calls, warmup, loss):
    optimizer = torch.optim.AdamW(module.parameters(), lr=1e-4, weight_decay=1e-4)

    def step():
        optimizer.zero_grad(set_to_none=True)
        loss(module).backward()
        torch.nn.utils.clip_grad_norm_(module.parameters(), 1.0)
        optimizer.step()

    module.train()
    return timing(calls, warmup, step)


def infer_timing(module, calls, warmup, f):
    module.eval()
    with torch.inference_mode():
        return timing(calls, warmup, lambda: f(module))


def counted_flops(f):
    """Floating-point operations of f's matmuls, convolutions and attention, as PyTorch's
    FlopCounterMode counts them (2 per multiply-add; elementwise work, norms and the optimiser's
    update are not counted)."""
    with FlopCounterMode(display=False) as counter:
        f()
    return counter.get_total_flops()


def work(module, infer, loss):
    """GFLOP of one inference call, and of the training step's forward and backward."""
    module.eval()
    # no_grad rather than inference_mode: the counter's module hooks need autograd's view tracking.
    with torch.no_grad():
        inference = counted_flops(lambda: infer(module))
    module.train()
    forward = counted_flops(lambda: loss(module))
    train = counted_flops(lambda: loss(module).backward())
    module.zero_grad(set_to_none=True)
    return {"inference_gflop": inference / 1e9, "forward_gflop": forward / 1e9, "train_step_gflop": train / 1e9}


def network(name, module, calls, warmup, infer, loss):
    """The network's size, counted work and (unless calls is 0) timings."""
    out = {"name": name, "parameters": sum(p.numel() for p in module.parameters())}
    if calls:
        out["inference"] = infer_timing(module, calls, warmup, infer)
        out["train_step"] = train_timing(module, calls, warmup, loss)
    out["work"] = work(module, infer, loss)
    return out


def training_work(work_by_name, batch, frames):
    """Counted GFLOP per training sample of `harness train`'s two stages."""
    # One co-training step on cached latents (policy/mind/src/train.rs): the text encoder, the UNet
    # and the DiT forward and backward, DiffMatcher forward and backward on the noisy clip plus a
    # forward on the clean clip (the stop-gradient target). The autoencoder stage trains on
    # batch x frames crops per step.
    co = ["text encoder", "3-D UNet", "DiffMatcher", "DiT"]
    gflop = sum(work_by_name[n]["train_step_gflop"] for n in co) + work_by_name["DiffMatcher"]["forward_gflop"]
    return {
        "what": "counted GFLOP per training sample (matmuls, convolutions, attention; forward and backward)",
        "co_training_gflop_per_step": gflop,
        "co_training_gflop_per_sample": gflop / batch,
        "autoencoder_gflop_per_crop": work_by_name["autoencoder"]["train_step_gflop"] / (batch * frames),
        "encode_gflop_per_frame": work_by_name["autoencoder"]["inference_gflop"],
    }


def measure(config, batch, calls, warmup):
    a, u, t, m, d = (config[k] for k in ("autoencoder", "unet", "text", "matcher", "dit"))
    side, frames = config["image_size"], config["frames"]
    ls, c = side // 8, a["latent_channels"]
    l, context_dim = t["context_length"], t["context_dim"]
    tokens = m["tokens"] if m["query_tokens"] else frames
    chunk, hidden = d["chunk"], d["hidden"]
    action_dim = len(config["actions"]["low"])
    condition_dim = STATE_DIM + t["width"]
    t_unet = float(config["lodiff"]["timestep"])
    t_matcher = max(config["lodiff"]["timestep"] - 1, 0)
    rows = 1 if config["hidiff"]["cfg_scale"] == 1.0 else 2
    # CLIP ids of "close the lid on the box": start, 6 words, end, padding.
    ids1 = torch.zeros(1, l, dtype=torch.int64)
    words = [49406, 3773, 518, 9747, 525, 518, 2774, 49407]
    ids1[0, : len(words)] = torch.tensor(words[:l])
    end = min(len(words), l) - 1
    idsb = ids1.repeat(batch, 1)
    mse = lambda x: x.pow(2).mean()
    crop = min(64, side)
    crops = pattern(batch * frames, 3, crop, crop)
    out = []

    net = TextEncoder(t)
    out.append(network("text encoder", net, calls, warmup, lambda n: n(ids1, [end]),
                       lambda n: sum(mse(y) for y in n(idsb, [end] * batch))))
    net = Autoencoder(a)
    image = pattern(1, 3, side, side)
    out.append(network("autoencoder", net, calls, warmup, lambda n: n.encode(image),
                       lambda n: mse(n.decode(n.encode(crops)) - crops)))
    net = Unet(u, c, context_dim)
    x1, ctx1 = pattern(1, 2 * c, frames, ls, ls), pattern(1, l, context_dim)
    xb, ctxb = pattern(batch, 2 * c, frames, ls, ls), pattern(batch, l, context_dim)
    t1, tb = torch.full((1,), t_unet), torch.full((batch,), t_unet)
    out.append(network("3-D UNet", net, calls, warmup, lambda n: n(x1, t1, ctx1),
                       lambda n: mse(n(xb, tb, ctxb))))
    net = DiffMatcher(m, c * ls * ls, frames, hidden, config["lodiff"]["train_steps"])
    clip1, clipb = pattern(1, c, frames, ls, ls), pattern(batch, c, frames, ls, ls)
    s1, sb = torch.full((1,), t_matcher), torch.full((batch,), t_matcher)
    out.append(network("DiffMatcher", net, calls, warmup, lambda n: n(clip1, s1),
                       lambda n: mse(n(clipb, sb))))
    net = Dit(d, action_dim, condition_dim)
    inputs = lambda b: (pattern(b, chunk, action_dim), torch.full((b,), 50.0), pattern(b, condition_dim), pattern(b, tokens, hidden))
    i1, ib = inputs(rows), inputs(batch)
    out.append(network("DiT", net, calls, warmup, lambda n: n(*i1), lambda n: mse(n(*ib))))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--report", required=True, help="`harness bench policy --networks --json` output")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--work-only", action="store_true",
                        help="count each network's work, no timing: --report may then be any `harness "
                             "bench policy --json` output or a checkpoint's config.json")
    parser.add_argument("--batch", type=int, default=16, help="training batch for --work-only")
    args = parser.parse_args()
    with open(args.report) as f:
        report = json.load(f)
    if args.work_only:
        config = report["config"]
        networks = measure(config, args.batch, 0, 0)
        print(json.dumps({
            "config": config["name"],
            "train_batch": args.batch,
            "frames": config["frames"],
            "networks": [{"network": n["name"], "parameters": n["parameters"], **n["work"]} for n in networks],
            "training_work": training_work({n["name"]: n["work"] for n in networks}, args.batch, config["frames"]),
        }, indent=1))
        return
    if "networks" not in report:
        raise SystemExit(f"{args.report}: no per-network timings; run `harness bench policy --networks --json`")
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    batch, calls = report["train_batch"], report["calls"]
    torch_networks = measure(report["config"], batch, calls, 2)
    rows = []
    for burn, ours in zip(report["networks"], torch_networks):
        assert burn["name"] == ours["name"]
        if burn["parameters"] != ours["parameters"]:
            raise SystemExit(f"{ours['name']}: {ours['parameters']} parameters in PyTorch, {burn['parameters']} in burn: not the same network")
        rows.append({
            "network": burn["name"],
            "parameters": burn["parameters"],
            "burn_inference_ms": burn["inference"]["median_ms"],
            "torch_inference_ms": ours["inference"]["median_ms"],
            "inference_ratio": burn["inference"]["median_ms"] / ours["inference"]["median_ms"],
            "burn_train_step_ms": burn["train_step"]["median_ms"],
            "torch_train_step_ms": ours["train_step"]["median_ms"],
            "train_step_ratio": burn["train_step"]["median_ms"] / ours["train_step"]["median_ms"],
            **ours["work"],
            # Achieved rates: the same counted work over each framework's time.
            "burn_train_gflops": ours["work"]["train_step_gflop"] / burn["train_step"]["median_ms"] * 1e3,
            "torch_train_gflops": ours["work"]["train_step_gflop"] / ours["train_step"]["median_ms"] * 1e3,
        })
    by_name = {r["network"]: r for r in rows}
    co_training = training_work(by_name, batch, report["config"]["frames"])
    co = ["text encoder", "3-D UNet", "DiffMatcher", "DiT"]
    # The rate each framework reaches on the co-training networks' training steps.
    for framework in ("burn", "torch"):
        ms = sum(by_name[n][f"{framework}_train_step_ms"] for n in co)
        co_training[f"{framework}_co_training_gflops"] = co_training["co_training_gflop_per_step"] / ms * 1e3
    print(json.dumps({
        "what": "median ms per call, burn (harness bench policy --networks) and PyTorch on the same CPU threads; ratio = burn / PyTorch",
        "config": report["config"]["name"],
        "burn_device": report["device_detail"],
        "torch": f"torch {torch.__version__}, {torch.get_num_threads()} threads",
        "train_batch": batch,
        "frames": report["config"]["frames"],
        "calls": calls,
        "networks": rows,
        "training_work": co_training,
    }, indent=1))


if __name__ == "__main__":
    main()
