"""What a MinD training would cost on a GPU: the counted work of one training sample (from
`scripts/bench_mind_torch.py`, which counts the matmuls, convolutions and attention of the five
networks layer for layer as policy/mind/src/ builds them) times the samples of a recipe, over a
GPU's peak FP32 rate at a stated utilisation. An estimate, not a measurement: say which
utilisation you assume, and check it against a short measured run when a GPU is at hand.

    /tmp/torchenv/bin/python scripts/bench_mind_torch.py --work-only --report ckpt/s/config.json > small-work.json
    python3 scripts/estimate_gpu_training.py small-work.json --steps 2000 --batch 16 \
        --autoencoder-steps 100 --cpu-samples-per-s 0.83

(`--report` takes a checkpoint's config.json or any `harness bench policy --json` output.)

`--cpu-samples-per-s` (what `harness train` printed on the CPU) turns the count into the rate the
CPU reached, the scale the GPU's utilisation is compared with.
"""

import argparse
import json

# Peak dense FP32 rates (vector units, no tensor cores: burn's kernels run MinD in f32) from the
# vendors' data sheets, in TFLOP/s.
GPUS = {
    "RTX 4090": 82.6,
    "A100 (SXM)": 19.5,
    "H100 (SXM)": 66.9,
    "L4": 30.3,
}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("work", help="the JSON that scripts/bench_mind_torch.py printed")
    parser.add_argument("--steps", type=int, default=2000, help="co-training steps")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--autoencoder-steps", type=int, default=100)
    parser.add_argument("--utilisation", type=float, nargs=2, default=[0.1, 0.3], metavar=("LOW", "HIGH"),
                        help="fraction of the GPU's peak FP32 rate reached (default 0.1 to 0.3)")
    parser.add_argument("--step-overhead-ms", type=float, default=20.0,
                        help="fixed time per training step besides the counted work (kernel launches and "
                             "synchronisation of a few thousand small ops; an assumption, default 20 ms)")
    parser.add_argument("--cpu-samples-per-s", type=float, help="co-training samples/s measured on the CPU")
    args = parser.parse_args()
    with open(args.work) as f:
        report = json.load(f)
    work = report["training_work"]
    frames = report["frames"]
    co = work["co_training_gflop_per_sample"]
    crop = work["autoencoder_gflop_per_crop"]
    # Stage one trains on batch x frames crops per step; the frozen autoencoder then encodes every
    # frame once (not counted: it depends on the dataset, and is a forward pass only).
    total_gflop = args.steps * args.batch * co + args.autoencoder_steps * args.batch * frames * crop
    out = {
        "config": report["config"],
        "recipe": f"{args.autoencoder_steps} autoencoder steps + {args.steps} co-training steps of {args.batch}",
        "co_training_gflop_per_sample": co,
        "total_pflop": total_gflop / 1e6,
        "gpus": {},
    }
    if args.cpu_samples_per_s:
        out["cpu_measured"] = {
            "co_training_samples_per_s": args.cpu_samples_per_s,
            "achieved_gflops": args.cpu_samples_per_s * co,
            "co_training_hours": args.steps * args.batch / args.cpu_samples_per_s / 3600,
        }
    low, high = args.utilisation
    overhead_s = args.step_overhead_ms / 1e3
    for name, tflops in GPUS.items():
        def seconds(u):
            compute = total_gflop / (tflops * 1e3 * u)
            return compute + (args.steps + args.autoencoder_steps) * overhead_s

        def co_rate(u):
            return args.batch / (args.batch * co / (tflops * 1e3 * u) + overhead_s)

        out["gpus"][name] = {
            "peak_fp32_tflops": tflops,
            "hours": [seconds(u) / 3600 for u in (high, low)],
            "co_training_samples_per_s": [co_rate(u) for u in (low, high)],
        }
    out["assumption"] = (f"{low:.0%} to {high:.0%} of peak FP32 plus {args.step_overhead_ms:g} ms per step; "
                         f"hours = [at {high:.0%}, at {low:.0%}], samples/s = [at {low:.0%}, at {high:.0%}]")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
