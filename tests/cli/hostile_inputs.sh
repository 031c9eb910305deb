#!/usr/bin/env bash
# Hostile inputs to the offline `terraloc` commands: each is refused within a
# few seconds and bounded memory, with a non-zero exit and a message that
# names the file, line or flag — never a crash, a hang or a NaN printed as a
# result.
set -uo pipefail
terraloc=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
# Every case runs under a 1 GiB address-space limit (memory must stay bounded),
# except in the sanitizer build: ASan reserves terabytes of shadow address
# space at start and cannot run under any such limit.
vlimit=1048576
# (Not `ldd | grep -q`: under pipefail, grep leaving at the first match can
# kill ldd with SIGPIPE and make the test read "no ASan".)
if [[ $(ldd "$terraloc" 2>/dev/null) == *libasan* ]]; then vlimit=unlimited; fi

# expect NAME EXPECTED_TEXT -- COMMAND...: non-zero exit (not a timeout or a
# signal) and EXPECTED_TEXT in stderr+stdout, within 10 s and 1 GiB.
expect() {
  local name=$1 want=$2
  shift 3
  local out rc
  out=$( (ulimit -v "$vlimit"; timeout 10 "$@") 2>&1)
  rc=$?
  if [[ $rc -eq 0 || $rc -eq 124 || $rc -ge 128 ]]; then
    echo "FAIL $name: exit $rc (want a refusal): ${out:0:300}"
    failures=$((failures + 1))
  elif [[ "$out" != *"$want"* ]]; then
    echo "FAIL $name: exit $rc but no '$want' in: ${out:0:300}"
    failures=$((failures + 1))
  elif (( ${#out} > 2000 )); then
    echo "FAIL $name: a ${#out}-byte message (values must be quoted short)"
    failures=$((failures + 1))
  else
    echo "ok   $name: ${out:0:160}"
  fi
}

# Row 1: not a regular file, endless lines, a 2 GB sparse file.
expect allan_dev_zero "/dev/zero: not a regular file (a character device)" -- "$terraloc" allan /dev/zero
expect import_dev_zero "/dev/zero: not a regular file" -- "$terraloc" map import-survey /dev/zero --out "$work/m.db"
expect allan_directory "not a regular file (a directory)" -- "$terraloc" allan "$work"
mkfifo "$work/fifo"
expect allan_fifo "not a regular file (a FIFO" -- "$terraloc" allan "$work/fifo"
truncate -s 2G "$work/sparse.csv"
expect allan_sparse_2g "exceeds the 1073741824-byte size limit" -- "$terraloc" allan "$work/sparse.csv"
expect import_sparse_2g "exceeds the 1073741824-byte size limit" -- "$terraloc" map import-survey "$work/sparse.csv" --out "$work/m.db"
head -c 5000000 /dev/zero > "$work/zeros.csv"
expect allan_endless_line "line 1: longer than the 1048576-byte line limit" -- "$terraloc" allan "$work/zeros.csv"

# Row 3: ±1e200 rates; NaN-producing flags.
{ echo "t_s,rate_dps"; for i in $(seq 0 999); do echo "$i.0,$(( i % 2 ? 1 : -1 ))e200"; done; } > "$work/huge.csv"
expect allan_huge_rates "column rate_dps: -1e+200 is beyond ±10000 °/s" -- "$terraloc" allan "$work/huge.csv"
expect allan_rate_nan "--rate: must be a finite number in [0, 1e+06]" -- "$terraloc" allan "$work/huge.csv" --rate nan
expect allan_confidence_one "--confidence: must be a finite number in (0, 1)" -- "$terraloc" allan "$work/huge.csv" --confidence 1

# Row 2: survey points jumping 25–160 m every 0.1 s.
{ echo "t_s,lat_deg,lon_deg,elev_m"
  awk 'BEGIN { lat = 40; for (k = 0; k < 300; k++) { lat += (25 + (k * 37) % 136) / 111030; printf "%.1f,%.8f,-77.0,300.0\n", 0.1 * k, lat } }'
} > "$work/jumps.csv"
expect import_jumps "row 2: position jumps" -- "$terraloc" map import-survey "$work/jumps.csv" --out "$work/m.db"
expect import_spacing_nan "--spacing: must be a finite number in [0.05, 50]" -- "$terraloc" map import-survey "$work/jumps.csv" --spacing nan --out "$work/m.db"

# Row 5: replay --rate 0 is a bad rate (refused before any connection).
{ echo "t_s,pitch_deg"; echo "0,0.1"; echo "0.1,0.2"; } > "$work/att.csv"
expect replay_rate_zero "--rate: must be a finite number in (0, 10000]" -- "$terraloc" replay "$work/att.csv" --rate 0
expect replay_speedup_negative "--speedup: must be a finite number in [0, 1e+06]" -- "$terraloc" replay "$work/att.csv" --speedup -1
expect replay_start_nan "--start must be SEGMENT,S_M[,V_MPS] with s in [0, 1e7] m" -- "$terraloc" replay "$work/att.csv" --start 0,nan
expect replay_start_negative_segment "not '-1,5'" -- "$terraloc" replay "$work/att.csv" --start -1,5
expect track_duration_inf "--duration: must be a finite number in (0, 1e+07]" -- "$terraloc" track --duration inf
expect imu_rate_negative "--rate: must be a finite number in (0, 1e+06]" -- "$terraloc" imu simulate --rate -5 --out "$work/x.csv"
expect sim_rate_nan "--rate: must be a finite number in (0, 10000]" -- "$terraloc" sim --rate nan
expect sim_vehicles_negative "--vehicles: Value -1 not in range" -- "$terraloc" sim --vehicles -1
expect sensor_N_nan "--N: must be a finite number in [0, 10]" -- "$terraloc" imu simulate --N nan --out "$work/x.csv"

# Row 6: a 50 MB field is quoted short (here it is beyond the line limit).
{ echo "t_s,rate_dps"; echo "0,1"; head -c 3000 /dev/zero | tr '\0' 'x'; echo ",1"; } > "$work/longfield.csv"
expect allan_long_field "…' (3000 bytes)" -- "$terraloc" allan "$work/longfield.csv"

# Row 7: a UTF-8 BOM before the header.
{ printf '\xEF\xBB\xBF'; echo "t_s,rate_dps"; for i in $(seq 0 99); do echo "$i.0,0.0$((i % 7))"; done; } > "$work/bom.csv"
out=$(timeout 10 "$terraloc" allan "$work/bom.csv" --json 2>&1)
if [[ $? -ne 0 || "$out" == *"missing column"* ]]; then
  echo "FAIL allan_bom: ${out:0:300}"; failures=$((failures + 1))
else
  echo "ok   allan_bom: a BOM before the header is dropped"
fi

# Study files: a number beyond double range in runs.csv (was: an uncaught
# std::out_of_range, abort) is refused naming the row.
study=(--grid-N 0.001 --grid-B 0.002 --sensors HG1700 --reps 2 --drive 20 --threads 1)
if timeout 120 "$terraloc" study run --out "$work/study" "${study[@]}" >/dev/null 2>&1; then
  sed -i '2s/^\([0-9]*,"[^"]*",[0-9]*,[0-9]*,\)[^,]*/\11e999/' "$work/study/runs.csv"
  expect study_runs_out_of_range "runs.csv row 2: a number out of range" -- "$terraloc" study run --out "$work/study" "${study[@]}"
else
  echo "FAIL study_runs_out_of_range: the small study did not run"; failures=$((failures + 1))
fi

# Number flags and lists of the load and study commands (refused before any connection).
expect load_rate_nan "--rate: must be a finite number" -- "$terraloc" load --rate nan
expect load_levels_negative "--levels: '-5' is not a vehicle count" -- "$terraloc" load --levels=-5,10
expect load_levels_junk "--levels: '1x' is not a vehicle count" -- "$terraloc" load --levels 1x
expect load_max_loss "--max-loss: must be a finite number" -- "$terraloc" load --max-loss 2
expect study_grid_nan "--grid-N: 'nan' is not a finite number" -- "$terraloc" study run --out "$work/s2" --grid-N nan
expect study_grid_junk "--grid-B: '0.1abc' is not a finite number" -- "$terraloc" study run --out "$work/s2" --grid-B 0.1abc

exit $(( failures > 0 ))
