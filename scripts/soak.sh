#!/usr/bin/env bash
# A realtime soak of missions back to back (issue 19.4): `herd run --mode realtime` missions
# with seeds 0, 1, 2, ... one after the other until their steps add up to STEPS (54,000 steps
# at 15 Hz is one hour of stepping), then one report over all of them: outcomes, held
# commands (the plant's misses), every stage's misses, late clock ticks, and the end-to-end
# latency percentiles of every step. Each mission is a fresh constellation (supervisor and
# processes start and stop once per mission), so the soak also checks that runs leave
# nothing behind for the next one.
#
#   scripts/soak.sh [STEPS] [OUT] [extra herd run flags...]
#   scripts/soak.sh 54000 out/bench/soak-1h --collect-poll-us 300 --realtime-priority 10
#
# Needs jq. HERD names the binary (default target/release/herd).
set -euo pipefail

total_steps=${1:-54000}
out=${2:-out/bench/soak}
shift $(($# < 2 ? $# : 2))
herd=${HERD:-target/release/herd}
command -v jq >/dev/null || { echo "soak.sh: needs jq" >&2; exit 2; }
[ -x "$herd" ] || { echo "soak.sh: no herd binary at $herd (cargo build --release, or set HERD)" >&2; exit 2; }
mkdir -p "$out"

began=$(date +%s)
steps=0
seed=0
failures=0
while [ "$steps" -lt "$total_steps" ]; do
  run="$out/mission-$seed"
  left=$((total_steps - steps))
  status=0
  "$herd" run --mode realtime --rate 15 --seed "$seed" --steps "$left" --out "$run" "$@" \
    >"$run.log" 2>&1 || status=$?
  if [ ! -f "$run/summary.json" ]; then
    echo "mission $seed: exit $status and no summary.json (see $run.log)" >&2
    failures=$((failures + 1))
    [ "$failures" -ge 3 ] && { echo "soak.sh: three missions without a summary, giving up" >&2; exit 1; }
    seed=$((seed + 1))
    continue
  fi
  ran=$(jq '.steps' "$run/summary.json")
  steps=$((steps + ran))
  printf 'mission %d: %s after %d steps (exit %d), %d of %d steps\n' \
    "$seed" "$(jq -r '.outcome' "$run/summary.json")" "$ran" "$status" "$steps" "$total_steps"
  seed=$((seed + 1))
done
ended=$(date +%s)

# Every step's end-to-end latency, µs (column 3 of latency_steps.csv; empty where missing).
latencies="$out/end_to_end_us.txt"
for f in "$out"/mission-*/latency_steps.csv; do tail -n +2 "$f" | cut -d, -f3; done | grep -v '^$' | sort -n >"$latencies"
count=$(wc -l <"$latencies")
pick() { # the q-quantile (nearest rank)
  local rank
  rank=$(awk -v n="$count" -v q="$1" 'BEGIN { r = int(n * q + 0.999999); if (r < 1) r = 1; print r }')
  sed -n "${rank}p" "$latencies"
}
missing=$(for f in "$out"/mission-*/latency_steps.csv; do tail -n +2 "$f" | cut -d, -f3; done | grep -c '^$' || true)

jq -s \
  --argjson wall "$((ended - began))" --argjson total "$steps" --argjson count "$count" --argjson missing "$missing" \
  --argjson p50 "$(pick 0.5)" --argjson p99 "$(pick 0.99)" --argjson p999 "$(pick 0.999)" \
  --argjson max "$(tail -n 1 "$latencies")" '
  {
    missions: length,
    steps: $total,
    wall_s: $wall,
    outcomes: (map(.outcome) | group_by(.) | map({key: .[0], value: length}) | from_entries),
    restarts: (map(.restart_count) | add),
    held_commands: (map(.misses.plant.count // 0) | add),
    stage_misses: (map(.misses | to_entries | map(select(.key != "plant") | .value.count) | add // 0) | add),
    late_clock_ticks: (map(.clock_misses) | add),
    budget_met_in: (map(select(.budget_met == true)) | length),
    end_to_end_us: { steps: $count, missing: $missing, p50: $p50, p99: $p99, p99_9: $p999, max: $max }
  }' "$out"/mission-*/summary.json | tee "$out/soak.json"
