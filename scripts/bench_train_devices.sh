#!/usr/bin/env bash
# MinD's training throughput on each --device, interleaved round by round in one binary so that the
# machine's drift hits every device alike: co-training samples/s (the median over a run's steps
# after the first, from train_log.csv), the autoencoder stage's crops/s and the encoding's frames/s.
#
#   scripts/bench_train_devices.sh DATA [ROUNDS=2] [STEPS=12] [DEVICES="cpu libtorch"] [EXTRA...]
#
# DATA is an ee_pose dataset (`harness collect --task close_box --episodes 4 --out DATA`). The
# binary is $HARNESS_BIN (default target/release/harness); `--device libtorch` needs a build with
# `--features tch` and PyTorch's libraries on LD_LIBRARY_PATH (see the README). EXTRA goes to
# `harness train` as it is (for example --video-every 4 or --micro-batches 1).
set -euo pipefail
data=${1:?usage: bench_train_devices.sh DATA [ROUNDS] [STEPS] [DEVICES] [EXTRA...]}
rounds=${2:-2}
steps=${3:-12}
devices=${4:-cpu libtorch}
shift $(($# < 4 ? $# : 4))
root=$(cd "$(dirname "$0")/.." && pwd)
harness=${HARNESS_BIN:-$root/target/release/harness}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "round,device,cotrain_samples_per_s,autoencoder_crops_per_s,encode_frames_per_s,wall_s"
for round in $(seq 1 "$rounds"); do
  for device in $devices; do
    out="$work/$device-$round"
    start=$(date +%s%N)
    "$harness" train --data "$data" --config tiny --out "$out" --steps "$steps" --batch 16 \
      --autoencoder-steps 3 --latent-variants 1 --checkpoint-every 1000000 --device "$device" "$@" \
      > "$work/log" 2>&1 || { cat "$work/log" >&2; exit 1; }
    wall=$(( ($(date +%s%N) - start) / 1000000 ))
    encode=$(sed -n 's/.*autoencoder frozen: \([0-9]*\) frame variants [a-z]* in \([0-9.]*\) s.*/\1 \2/p' "$work/log" |
      awk '{ printf "%.1f", $1 / $2 }')
    python3 - "$out/train_log.csv" "$round" "$device" "$encode" "$wall" <<'EOF'
import csv, statistics, sys
path, round_, device, encode, wall = sys.argv[1:]
rows = list(csv.DictReader(open(path)))
def median(stage):
    rates = [float(r["samples_per_s"]) for r in rows if r["stage"] == stage][1:]
    return f"{statistics.median(rates):.2f}" if rates else ""
print(f"{round_},{device},{median('2')},{median('1')},{encode},{int(wall) / 1000:.1f}")
EOF
  done
done
