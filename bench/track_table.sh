#!/usr/bin/env bash
# Tracking accuracy table: `terraloc track --json` for every sensor on seeds
# FIRST..LAST, with and without stops (and optionally unknown start), then a
# markdown table per setting: runs < 1 m, the range of mean |e| over the runs
# that kept the vehicle, and the seeds that lost it (final |e| > 50 m, the
# study's kLostFinalErrorM, or no fix at all); unknown start adds the distance
# driven before the particle filter's fix. Bounded: one 150 s drive per sensor and seed,
# each call with a 120 s timeout.
#
#   bench/track_table.sh [BUILD_DIR] [OUT_DIR]
#   SEEDS="1 2 ... 10" SENSORS=tactical,HG1700,Landmark30,Landmark10,ADIS16367
#   STOPS="0.3 0" UNKNOWN=1 (also --unknown-start) EXTRA="--mode strapdown"
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/track-table}
SEEDS=${SEEDS:-$(seq 1 10)}
SENSORS=${SENSORS:-tactical,HG1700,Landmark30,Landmark10,ADIS16367}
STOPS=${STOPS:-0.3 0}
UNKNOWN=${UNKNOWN:-0}
read -r -a EXTRA_ARGS <<<"${EXTRA:-}"
mkdir -p "$OUT"
RUNS=$OUT/runs.jsonl
: >"$RUNS"
settings=()
for p in $STOPS; do
  settings+=("known:$p")
  [[ $UNKNOWN == 1 ]] && settings+=("unknown:$p")
done
for st in "${settings[@]}"; do
  start=${st%%:*} p=${st##*:}
  flag=()
  [[ $start == unknown ]] && flag=(--unknown-start)
  for seed in $SEEDS; do
    timeout 120 "$BUILD/bin/terraloc" track --sensor "$SENSORS" --stop-probability "$p" --seed "$seed" \
      "${flag[@]}" "${EXTRA_ARGS[@]}" --json |
      jq -c --arg start "$start" --argjson p "$p" --argjson seed "$seed" \
        '.runs[] | {start: $start, stops: $p, seed: $seed, sensor, mean_abs_error_m, final_abs_error_m,
                    converged, converged_after_m, relocations, wrong_branch_samples}' >>"$RUNS"
  done
done
python3 - "$RUNS" <<'EOF'
import json, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
sensors = list(dict.fromkeys(r["sensor"] for r in runs))
settings = list(dict.fromkeys((r["start"], r["stops"]) for r in runs))
print("| sensor | " + " | ".join(f"{s} start, stops {p}" for s, p in settings) + " |")
print("|---" * (len(settings) + 1) + "|")
for sen in sensors:
    cells = []
    for s, p in settings:
        rs = [r for r in runs if r["sensor"] == sen and r["start"] == s and r["stops"] == p]
        # A run that never got a fix (unknown start) counts as lost.
        bad = lambda r: r["final_abs_error_m"] > 50.0 or not r["converged"]
        kept = [r for r in rs if not bad(r)]
        lost = [r["seed"] for r in rs if bad(r)]
        sub = sum(1 for r in kept if r["mean_abs_error_m"] < 1.0)
        rng = (f"{min(r['mean_abs_error_m'] for r in kept):.2f}–{max(r['mean_abs_error_m'] for r in kept):.2f}"
               if kept else "–")
        conv = [r["converged_after_m"] for r in kept]
        fix = f"; fix after {min(conv):.0f}–{max(conv):.0f} m" if s == "unknown" and conv else ""
        cells.append(f"{sub}/{len(rs)} < 1 m; kept {rng}; lost {len(lost)}" + (f" ({', '.join(map(str, lost))})" if lost else "") + fix)
    print(f"| {sen} | " + " | ".join(cells) + " |")
EOF
