#!/usr/bin/env bash
# Trains models/policy-scale again (issue 13) in three stages: the shipped recipe over five
# team sizes (8 + 3 and Table V's four); that run resumed with a fresh seed, whose episode
# 6,800 is models/policy-scale/stage-2; and that actor fine-tuned with itself as teacher on
# scale-15v10, 15 + 10 drawn half the time, whose episode 15,000 is the model. The stages
# run one after the other; on the 2-core development machine they took about 67, 25 and
# 50 minutes (the last beside other work on the second core).
#
#   scripts/train-policy-scale.sh [OUT] [MODEL_DIR]
#   scripts/train-policy-scale.sh out/policy-scale models/policy-scale
#   FROM_STAGE_2=models/policy-scale/stage-2 scripts/train-policy-scale.sh out/ft models/policy-scale
#
# FROM_STAGE_2 names an actor-only folder of stage 2's episode 6,800 and runs stage 3 alone
# from it. HERD names the binary (default target/release/herd). A resumed run is stopped
# once the checkpoint it is after exists. Nothing is copied unless every stage finished it.
set -euo pipefail

out=${1:-out/policy-scale}
model_dir=${2:-models/policy-scale}
herd=${HERD:-target/release/herd}
[ -x "$herd" ] || { echo "train-policy-scale.sh: no herd binary at $herd (cargo build --release, or set HERD)" >&2; exit 2; }

# The teams beside train's 8 + 3, each with its swarm square scaled as in the scale files.
team_15v10='defenders.count=15;attackers.count=10;start.swarm_square_side=4.564'
team_30v15='defenders.count=30;attackers.count=15;start.swarm_square_side=5.590'
team_40v15='defenders.count=40;attackers.count=15;start.swarm_square_side=5.590'
team_50v20='defenders.count=50;attackers.count=20;start.swarm_square_side=6.455'
stage_2=$out/resumed/checkpoints/ep006800
wanted=$out/fine-tuned/checkpoints/ep015000

# Runs `herd train ARGS...` in the background until the checkpoint folder $1 is written
# in full, then stops it; fails if the run ended before.
train_until() {
  local checkpoint=$1
  shift
  "$herd" train "$@" &
  local trainer=$!
  # A checkpoint writes metadata.json, actor.bpk, then critics.bpk.
  until [ -f "$checkpoint/critics.bpk" ] || ! kill -0 "$trainer" 2>/dev/null; do sleep 10; done
  sleep 5 # let the last file be written in full
  kill "$trainer" 2>/dev/null || true # SIGTERM: a background job of a script ignores SIGINT
  wait "$trainer" || true
  [ -f "$checkpoint/actor.bpk" ] || { echo "train-policy-scale.sh: the run ended before $checkpoint" >&2; exit 1; }
}

if [ -z "${FROM_STAGE_2:-}" ]; then
  # Stage 1: the shipped model's command with the team drawn per episode among 8 + 3,
  # 15 + 10, 30 + 15 and 50 + 20 (RESULTS.md §7, "the shipped recipe over team sizes").
  "$herd" train --scenario train --init mixed --reward state-dependent --algo td3 --pipeline td3bc \
    --episodes 4000 --seed 2 --demo-episodes 1000 --bc-steps 20000 --frozen-steps 30000 \
    --actor-lr 1e-3 --bc-alpha 2.5 \
    --variant "$team_15v10" --variant "$team_30v15" --variant "$team_50v20" \
    --out "$out/team-sizes"
  # Stage 2: resumed from its last checkpoint with seed 4, 40 + 15 added to the draw.
  train_until "$stage_2" --scenario train --init mixed --reward state-dependent --algo td3 --pipeline td3bc \
    --episodes 6000 --seed 4 --actor-lr 1e-3 --bc-alpha 2.5 --minutes 70 \
    --resume "$out/team-sizes/checkpoints/ep004000" \
    --variant "$team_15v10" --variant "$team_30v15" --variant "$team_40v15" --variant "$team_50v20" \
    --out "$out/resumed"
  # Stage 3 starts from the actor alone, as models/policy-scale/stage-2 holds it.
  FROM_STAGE_2=$out/stage-2
  mkdir -p "$FROM_STAGE_2"
  cp "$stage_2/actor.bpk" "$stage_2/metadata.json" "$FROM_STAGE_2/"
fi
# Stage 3: fresh critics warm up for 60,000 steps with the actor frozen, then TD3+BC with a
# small actor step and the stage-2 actor as the teacher of the cloning term, on scale-15v10
# (its obstacle and safe areas) with 15 + 10 drawn half the time (RESULTS.md §7).
train_until "$wanted" --scenario scale-15v10 --init front --resume "$FROM_STAGE_2" --teacher "$FROM_STAGE_2" \
  --pipeline td3bc --algo td3 --episodes 20000 --minutes 80 --checkpoint-every 100 \
  --actor-lr 3e-5 --bc-alpha 0.5 --frozen-steps 60000 --seed 11 \
  --variant "defenders.count=15" --variant "defenders.count=15" \
  --variant "$team_30v15" --variant "$team_40v15" --variant "$team_50v20" \
  --eval-episodes 20 --out "$out/fine-tuned"
mkdir -p "$model_dir"
cp "$wanted/actor.bpk" "$wanted/metadata.json" "$model_dir/"
echo "wrote $model_dir from $wanted"
