#!/usr/bin/env bash
# Trains models/policy-scale again (issue 13): the shipped recipe over five team sizes
# (8 + 3 and Table V's four), then that run resumed with a fresh seed, and the checkpoint
# of episode 6,800 of the resumed run copied into the model folder. Both stages run on one
# core; on the 2-core development machine they took about 67 and 25 minutes.
#
#   scripts/train-policy-scale.sh [OUT] [MODEL_DIR]
#   scripts/train-policy-scale.sh out/policy-scale models/policy-scale
#
# HERD names the binary (default target/release/herd). The resumed run is stopped once the
# checkpoint it is after exists. Nothing is copied unless both stages finished it.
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
wanted=$out/resumed/checkpoints/ep006800

# Stage 1: the shipped model's command with the team drawn per episode among 8 + 3,
# 15 + 10, 30 + 15 and 50 + 20 (RESULTS.md §7, "the shipped recipe over team sizes").
"$herd" train --scenario train --init mixed --reward state-dependent --algo td3 --pipeline td3bc \
  --episodes 4000 --seed 2 --demo-episodes 1000 --bc-steps 20000 --frozen-steps 30000 \
  --actor-lr 1e-3 --bc-alpha 2.5 \
  --variant "$team_15v10" --variant "$team_30v15" --variant "$team_50v20" \
  --out "$out/team-sizes"

# Stage 2: resumed from its last checkpoint with seed 4, 40 + 15 added to the draw.
"$herd" train --scenario train --init mixed --reward state-dependent --algo td3 --pipeline td3bc \
  --episodes 6000 --seed 4 --actor-lr 1e-3 --bc-alpha 2.5 --minutes 70 \
  --resume "$out/team-sizes/checkpoints/ep004000" \
  --variant "$team_15v10" --variant "$team_30v15" --variant "$team_40v15" --variant "$team_50v20" \
  --out "$out/resumed" &
trainer=$!
# A checkpoint writes metadata.json, actor.bpk, then critics.bpk.
until [ -f "$wanted/critics.bpk" ] || ! kill -0 "$trainer" 2>/dev/null; do sleep 10; done
sleep 5 # let the last file be written in full
kill "$trainer" 2>/dev/null || true # SIGTERM: a background job of a script ignores SIGINT
wait "$trainer" || true
[ -f "$wanted/actor.bpk" ] || { echo "train-policy-scale.sh: the resumed run ended before $wanted" >&2; exit 1; }

mkdir -p "$model_dir"
cp "$wanted/actor.bpk" "$wanted/metadata.json" "$model_dir/"
echo "wrote $model_dir from $wanted"
