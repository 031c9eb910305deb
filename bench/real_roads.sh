#!/usr/bin/env bash
# Real-road tracking table: on the shared I-376 passes (../shared/data/i376-parkway,
# not part of the project), every ordered pair of same-direction passes — map
# from one (`map import-survey --col-quality rtk_fixed`), drive from the other
# (`track --log --col-quality rtk_fixed`, scored against its own GNSS track) —
# for each sensor profile, with the odometer (the log's speed_mps) and without,
# known start (the truth track's first point) and unknown start. Prints one
# markdown table per setting and writes every run to OUT/runs.jsonl.
#
#   bench/real_roads.sh [BUILD_DIR] [OUT_DIR]
#   DATA=../shared/data/i376-parkway SENSORS=HG1700,ADIS16367
#   SETTINGS="known:odo known:noodo unknown:odo" EXTRA="--no-guard" (extra track flags)
#   GUARD=S: the quality column's guard band for maps and drives (--quality-guard; default the tools')
#   MULTI=1 (default): also each pass against the merged map of all other passes of its direction
#   ODO_SCALE=F: the drives' speed_mps times F (a wheel odometer's scale error; the maps are
#   built from the passes as they are), copies written to OUT/odo-scaled/
# Bounded: 14 pairs x settings, each call with a 300 s timeout.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
OUT=${2:-$ROOT/out/real-roads}
DATA=${DATA:-$ROOT/../shared/data/i376-parkway}
SENSORS=${SENSORS:-HG1700,ADIS16367}
SETTINGS=${SETTINGS:-known:odo known:noodo unknown:odo}
read -r -a EXTRA_ARGS <<<"${EXTRA:-}"
Q=(--col-quality rtk_fixed)
[[ -n ${GUARD:-} ]] && Q+=(--quality-guard "$GUARD")
if [ ! -d "$DATA" ]; then
  echo "real_roads: no data at $DATA (the shared I-376 passes); nothing to run" >&2
  exit 2
fi
BIN=$BUILD/bin/terraloc
mkdir -p "$OUT/maps"
MAPDATA=$DATA  # the passes maps are built from
if [[ -n ${ODO_SCALE:-} ]]; then
  # Drives read from copies whose speed_mps is scaled; maps from the originals.
  mkdir -p "$OUT/odo-scaled"
  for f in "$MAPDATA"/*.csv; do
    awk -F, -v OFS=, -v k="$ODO_SCALE" 'NR==1{for(i=1;i<=NF;i++) if($i=="speed_mps") c=i; print; next}
      {if(c) $c=sprintf("%.3f", $c*k); print}' "$f" >"$OUT/odo-scaled/$(basename "$f")"
  done
  DATA=$OUT/odo-scaled
fi
RUNS=$OUT/runs.jsonl
: >"$RUNS"
# Direction of a pass: eastbound if its last fix is east of its first.
declare -A dir
passes=()
for f in "$MAPDATA"/*.csv; do
  name=$(basename "$f" .csv)
  passes+=("$name")
  dir[$name]=$(awk -F, 'NR==2{x=$3} END{print ($3>x) ? "east" : "west"}' "$f")
  # Always rebuilt (a second each): a map kept from an earlier run may have
  # been made with other import options.
  "$BIN" map import-survey "$f" "${Q[@]}" --out "$OUT/maps/$name.db" >/dev/null
done
# Leave one out (MULTI=1, on by default): each pass driven against the map of
# every other pass of its direction merged (`map import-survey --passes`).
if [[ ${MULTI:-1} == 1 ]]; then
  for d in "${passes[@]}"; do
    others=()
    for m in "${passes[@]}"; do [[ $m != "$d" && ${dir[$m]} == "${dir[$d]}" ]] && others+=("$MAPDATA/$m.csv"); done
    (( ${#others[@]} >= 2 )) || continue
    "$BIN" map import-survey --passes "${others[@]}" "${Q[@]}" --out "$OUT/maps/all-but-$d.db" >/dev/null
    timeout 300 "$BIN" track --map "$OUT/maps/all-but-$d.db" --log "$DATA/$d.csv" "${Q[@]}" \
      --sensor "$SENSORS" "${EXTRA_ARGS[@]}" --json |
      jq -c --arg map "all but $d" --arg drive "$d" --arg dir "${dir[$d]}" \
        '.runs[] | {start: "known", odo: "odo-multi", map: $map, drive: $drive, dir: $dir, sensor,
                    median_abs_error_m, p95_abs_error_m, mean_abs_error_m, max_abs_error_m, lost,
                    converged_after_m, nees_mean, nis_mean, nees_in_95_band, nis_in_95_band}' >>"$RUNS"
  done
fi
for st in $SETTINGS; do
  start=${st%%:*} odo=${st##*:}
  flags=()
  [[ $start == unknown ]] && flags+=(--unknown-start)
  [[ $odo == noodo ]] && flags+=(--no-odometer)
  for m in "${passes[@]}"; do
    for d in "${passes[@]}"; do
      [[ $m == "$d" || ${dir[$m]} != "${dir[$d]}" ]] && continue
      timeout 300 "$BIN" track --map "$OUT/maps/$m.db" --log "$DATA/$d.csv" "${Q[@]}" \
        --sensor "$SENSORS" "${flags[@]}" "${EXTRA_ARGS[@]}" --json |
        jq -c --arg start "$start" --arg odo "$odo" --arg map "$m" --arg drive "$d" --arg dir "${dir[$m]}" \
          '.runs[] | {start: $start, odo: $odo, map: $map, drive: $drive, dir: $dir, sensor,
                      median_abs_error_m, p95_abs_error_m, mean_abs_error_m, max_abs_error_m, lost,
                      converged_after_m, nees_mean, nis_mean, nees_in_95_band, nis_in_95_band}' >>"$RUNS"
    done
  done
done
python3 - "$RUNS" <<'PY'
import json, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
def short(n):  # i376_2024-07-11-13-15-43 -> 13:15; "all but X" -> "all but 13:15"
    pre = "all but " if n.startswith("all but ") else ""
    return pre + ":".join(n.split("-")[-3:-1])
for key in dict.fromkeys((r["start"], r["odo"]) for r in runs):
    rs = [r for r in runs if (r["start"], r["odo"]) == key]
    sensors = list(dict.fromkeys(r["sensor"] for r in rs))
    what = {"odo": "odometer", "noodo": "no odometer", "odo-multi": "odometer, map from all other passes (--passes)"}
    print(f"\n### {key[0]} start, {what[key[1]]}\n")
    print("| map → drive | " + " | ".join(f"{s} median / p95 / max [m]" for s in sensors) + " |")
    print("|---" * (len(sensors) + 1) + "|")
    pairs = list(dict.fromkeys((r["map"], r["drive"]) for r in rs))
    f = lambda v: "–" if v is None else f"{v:.2f}"
    for m, d in pairs:
        cells = []
        for s in sensors:
            r = next(x for x in rs if x["map"] == m and x["drive"] == d and x["sensor"] == s)
            c = f"{f(r['median_abs_error_m'])} / {f(r['p95_abs_error_m'])} / {f(r['max_abs_error_m'])}"
            if r["lost"]: c += " **lost**"
            if key[0] == "unknown": c += f" (fix after {r['converged_after_m']:.0f} m)"
            cells.append(c)
        direction = next(x["dir"] for x in rs if x["map"] == m)
        print(f"| {short(m)} → {short(d)} ({direction}) | " + " | ".join(cells) + " |")
    for s in sensors:
        x = [r for r in rs if r["sensor"] == s]
        ok = lambda r: (r["median_abs_error_m"] or 1e9) <= 1 and (r["p95_abs_error_m"] or 1e9) <= 5 and not r["lost"]
        med = sorted(r["median_abs_error_m"] or 1e9 for r in x)
        print(f"\n{s}: {sum(map(ok, x))}/{len(x)} pairs meet median ≤ 1 m, p95 ≤ 5 m, not lost; "
              f"lost {sum(r['lost'] for r in x)}; worst median {med[-1]:.2f} m, worst p95 "
              f"{max(r['p95_abs_error_m'] or 1e9 for r in x):.2f} m; NIS in 95 % band "
              f"{100*sum(r['nis_in_95_band'] or 0 for r in x)/len(x):.0f} % of updates, NEES in band "
              f"{100*sum(r['nees_in_95_band'] or 0 for r in x)/len(x):.0f} % of samples (means over pairs)")
PY
echo "runs: $RUNS"
