#!/usr/bin/env bash
# MinD's training campaign, outside CI: the full model on the seven RLBench tasks (ee_pose), its
# action-only ablation with the same budget (the paper's Table 3) and the ee_delta model of the
# three real-world tasks. Each call runs one stage of at most --budget minutes and can be repeated
# on any machine: it goes on from whatever exists.
#
#   scripts/campaign.sh status                 where it stands, and the next command
#   scripts/campaign.sh run [--budget MIN]     one stage (default 85 minutes), then `status`
#
# The full state of each training lives under $MIND_CAMPAIGN (default ~/mind-campaign): the
# demonstrations, the checkpoint folder with AdamW's moments and the latent cache, and the kept
# checkpoints of the learning curve. After a stage that trained, a compact snapshot of each
# training that moved is written to policy/campaign/<name>/ (f16 weights, no optimizer state, no
# latents: `harness checkpoint --snapshot`), to be committed before the session stops. On a
# machine without the full state, a stage regenerates the demonstrations from their seeds
# (compared with the snapshot's data manifest: a physics change since can change some), resumes
# from the snapshot (AdamW re-warmed over 250 steps, `harness train --rewarm`) and encodes the
# latents again.
#
# Learning curves: every kept checkpoint (every 2,000 steps) is scored right after its stage by
# its held-out keyframe error (3 demonstrations per task from --seed 777), one row per step in
# policy/campaign/<name>/curve.csv, which the snapshot keeps; success along the curve is
# scripts/learning_curve.sh on the kept checkpoints while they exist.
#
# Everything runs on both cores: run nothing timed beside it.
set -euo pipefail
cd "$(dirname "$0")/.."
root=${MIND_CAMPAIGN:-$HOME/mind-campaign}
harness=${HARNESS:-target/release/harness}
snapshots=policy/campaign

# name | dataset | steps | options of its own, in the order they train. Shared: the recipe of
# the README's 30,000-step action-only model (lr 3e-4, warmup 500, one latent variant), with an
# autoencoder stage of 300 steps warmed up over 30 (that recipe's 100 steps under a 500-step
# warmup never reached --lr: reconstruction 0.157 against 0.028). The full model goes first: it
# was half-way when the action-only model had to be trained again (until 71bf3e0 a fresh
# training never updated its output heads; the full model's first resume, at autoencoder step 7,
# had made them trainable).
trainings=(
  "mind|rlbench|30000|--video-every 4"
  "action-only|rlbench|30000|--ablation action-only"
  "real|real|12000|--video-every 4"
)
common=(--config tiny --batch 16 --lr 3e-4 --warmup 500 --autoencoder-steps 300
  --autoencoder-warmup 30 --latent-variants 1 --checkpoint-every 250 --keep-every 2000 --seed 0)

usage() { echo "usage: scripts/campaign.sh status | run [--budget MINUTES]" >&2; exit 2; }
command=${1:-status}
budget_min=85
shift || true
while [ $# -gt 0 ]; do
  case $1 in
    --budget) budget_min=${2:?--budget takes minutes}; shift 2 ;;
    *) usage ;;
  esac
done
[[ $budget_min =~ ^[0-9]+$ ]] || { echo "error: --budget $budget_min: whole minutes" >&2; exit 2; }
[ -x "$harness" ] || { echo "error: $harness is not built (cargo build --release -p harness)" >&2; exit 2; }
mkdir -p "$root"
log="$root/campaign.log"
say() { echo "$(date -u +%FT%TZ) $*" | tee -a "$log" >&2; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(d.get(sys.argv[2], 0))" "$@"; }

started=$(date +%s)
left_s() { echo $(( budget_min * 60 - ($(date +%s) - started) )); }

# dataset NAME: collected once from fixed seeds; the same on every machine.
dataset() {
  local name=$1 dir="$root/data/$1"
  [ -f "$dir/.complete" ] && { echo "$dir"; return; }
  local args
  case $name in
    rlbench) args=(--task rlbench --episodes 100) ;;
    real) args=(--task real --episodes 100) ;;
    heldout) args=(--task rlbench --episodes 3 --seed 777) ;;
  esac
  say "collecting $name (${args[*]}) into $dir"
  rm -rf "$dir"
  "$harness" collect "${args[@]}" --cameras front --out "$dir" >>"$log" 2>&1
  touch "$dir/.complete"
  echo "$dir"
}

# data_changes SNAPSHOT DATA: how many of the regenerated demonstrations differ (seed or length)
# from the ones the training learnt from; 0 when they are the same.
data_changes() {
  python3 - "$1/data_manifest.json" "$2/manifest.json" <<'EOF'
import json, sys
keys = ("task", "variation", "seed", "steps")
a, b = ({tuple(e[k] for k in keys) for e in json.load(open(p))["episodes"]} for p in sys.argv[1:])
print(len(b - a))
EOF
}

# curve NAME: the held-out keyframe error of each kept checkpoint not scored yet.
curve() {
  local name=$1 ckpt="$root/ckpt/$1" file="$snapshots/$1/curve.csv"
  [ -d "$ckpt/steps" ] || return 0
  local heldout
  heldout=$(dataset heldout)
  mkdir -p "$snapshots/$name"
  [ -f "$file" ] || echo "step,plans,position_mm,rotation_deg,gripper_agree_pct,stay_put_mm" >"$file"
  for dir in "$ckpt"/steps/*/; do
    local step=$((10#$(basename "$dir")))
    grep -q "^$step," "$file" && continue
    [ "$name" = real ] && continue # ee_delta: no keyframes; its curve is success (learning_curve.sh)
    "$harness" checkpoint "$dir" --keyframe-error "$heldout" >"$root/curve-$name-$step.txt" 2>>"$log"
    awk -v step="$step" '/^  all tasks /{print step "," $4 "," $5 "," $6 "," $7+0 "," $8}' \
      "$root/curve-$name-$step.txt" >>"$file"
  done
}

status() {
  local stages=0
  [ -f "$snapshots/stages.csv" ] && stages=$(( $(wc -l <"$snapshots/stages.csv") - 1 ))
  echo "MinD campaign: $stages stage(s) so far ($snapshots/stages.csv); full state in $root, snapshots in $snapshots/"
  local next="" entry name data steps options
  for entry in "${trainings[@]}"; do
    IFS='|' read -r name data steps options <<<"$entry"
    local full="$root/ckpt/$name" step=0 seconds=0 where="not started"
    if [ -f "$full/train_state.json" ]; then
      step=$(json "$full/train_state.json" step); seconds=$(json "$full/train_state.json" seconds)
      where="full state in $full"
    elif [ -f "$snapshots/$name/snapshot.json" ]; then
      step=$(json "$snapshots/$name/train_state.json" step)
      seconds=$(json "$snapshots/$name/train_state.json" seconds)
      where="snapshot only ($snapshots/$name)"
    fi
    local rest="left: unknown until it has trained"
    if [ "$step" -gt 0 ]; then
      rest=$(python3 -c 'import sys; done, want, s = map(float, sys.argv[1:])
print(f"left: about {(want - done) * s / done / 60:.0f} min of training at its rate so far")' \
        "$step" "$steps" "$seconds")
    fi
    if [ "$step" -ge "$steps" ]; then
      echo "  $name: done, $step/$steps steps ($where)"
    else
      echo "  $name: step $step/$steps ($where); $rest"
      [ -n "$next" ] || next=$name
    fi
  done
  if [ -n "$next" ]; then
    echo "next: scripts/campaign.sh run --budget 85   (goes on with '$next')"
  else
    echo "every training is done: evaluate (README: the campaign) and remove $snapshots/"
  fi
}

# One stage. A function, so that bash has read all of it before it starts: editing this file
# while a stage runs does not change what the stage does.
stage() {
moved=()
for entry in "${trainings[@]}"; do
  IFS='|' read -r name data steps options <<<"$entry"
  full="$root/ckpt/$name"
  snap="$snapshots/$name"
  if [ -f "$full/train_state.json" ] && [ "$(json "$full/train_state.json" step)" -ge "$steps" ]; then
    continue
  fi
  if [ -f "$snap/snapshot.json" ] && [ "$(json "$snap/train_state.json" step)" -ge "$steps" ] \
    && ! [ -f "$full/train_state.json" ]; then
    continue
  fi
  [ "$(left_s)" -gt 900 ] || { say "less than 15 minutes of the budget left: stopping before $name"; break; }
  dir=$(dataset "$data")
  resume=()
  if [ -f "$full/train_state.json" ]; then
    resume=(--resume)
  elif [ -f "$snap/snapshot.json" ]; then
    # The same seeds give the same demonstrations unless the physics changed since they were
    # collected (the expert then succeeds at other steps, or fails other seeds): the training goes
    # on with the regenerated ones, and says how many differ.
    changed=$(data_changes "$snap" "$dir")
    [ "$changed" -eq 0 ] || say "$name: $changed of the regenerated demonstrations in $dir differ from the snapshot's data (a physics change since it was collected); training goes on with them"
    say "$name: no full state here; resuming from the snapshot $snap"
    mkdir -p "$(dirname "$full")"
    cp -r "$snap" "$full"
    resume=(--resume)
  fi
  read -r -a own <<<"$options"
  from=0
  [ -f "$full/train_state.json" ] && from=$(json "$full/train_state.json" step)
  where=fresh
  [ ${#resume[@]} -gt 0 ] && where=$([ -f "$full/optimizer.bpk" ] && echo full-state || echo snapshot)
  began=$(date +%s)
  say "$name: training towards $steps steps for at most $(( $(left_s) / 60 )) min ${resume[*]:-(fresh)}"
  "$harness" train --data "$dir" --out "$full" --steps "$steps" "${common[@]}" "${own[@]}" \
    --time-limit "$(left_s)s" "${resume[@]}" >>"$log" 2>&1
  to=$(json "$full/train_state.json" step)
  say "$name: at step $to/$steps"
  # One row per stage: what a training cost, on which machine.
  record="$snapshots/stages.csv"
  mkdir -p "$snapshots"
  [ -f "$record" ] || echo "date,training,from_step,to_step,wall_s,samples_per_wall_s,resumed_from,cpu,cores" >"$record"
  wall=$(( $(date +%s) - began ))
  cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//; s/,/ /g')
  echo "$(date -u +%FT%TZ),$name,$from,$to,$wall,$(python3 -c 'import sys; a, b, w = map(float, sys.argv[1:]); print(f"{(b - a) * 16 / max(w, 1):.1f}")' "$from" "$to" "$wall"),$where,$cpu,$(nproc)" >>"$record"
  [ "$to" -ge "$steps" ] || break
done

# Every training whose full state is ahead of its snapshot (this stage's, or one a killed stage
# left): its new kept checkpoints scored, its snapshot replaced.
for entry in "${trainings[@]}"; do
  IFS='|' read -r name data steps options <<<"$entry"
  full="$root/ckpt/$name"
  [ -f "$full/train_state.json" ] || continue
  snapped=-1
  [ -f "$snapshots/$name/snapshot.json" ] && snapped=$(json "$snapshots/$name/train_state.json" step)
  [ "$(json "$full/train_state.json" step)" -gt "$snapped" ] || continue
  curve_file="$snapshots/$name/curve.csv"
  kept=""
  [ -f "$curve_file" ] && kept=$(mktemp) && cp "$curve_file" "$kept"
  "$harness" checkpoint "$full" --snapshot "$snapshots/$name" | tee -a "$log"
  [ -n "$kept" ] && cp "$kept" "$curve_file" && rm -f "$kept"
  curve "$name"
  moved+=("$name")
done
status
[ ${#moved[@]} -eq 0 ] || echo "commit the snapshots: git add $snapshots && git commit -m 'MinD campaign: snapshots at ...'"
}

# On one line with its exit: bash reads a script as it runs, and an edit of this file during a
# stage must not make it read on from the old offset.
case $command in status) status ;; run) stage ;; *) usage ;; esac; exit
