#!/usr/bin/env bash
# A study interrupted mid-run (runs.csv cut inside a row) resumes without
# redoing finished runs and ends with exactly the rows of an uninterrupted run.
set -euo pipefail
terraloc=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
args=(--grid-N 0.001,0.01 --grid-B 0.002 --sensors HG1700 --reps 3 --drive 40 --threads 2)
"$terraloc" study run --out "$work/full" "${args[@]}" >/dev/null
"$terraloc" study run --out "$work/cut" "${args[@]}" >/dev/null
# Keep the header and 4 runs, then half of the 5th row (a torn write).
{ head -n 5 "$work/cut/runs.csv"; sed -n 6p "$work/cut/runs.csv" | cut -c1-20 | tr -d '\n'; } > "$work/cut/runs.tmp"
mv "$work/cut/runs.tmp" "$work/cut/runs.csv"
out=$("$terraloc" study run --out "$work/cut" "${args[@]}" 2>&1)
[[ $out == *"4 of 9 runs already done"* ]] || { echo "resume did not reuse the 4 finished runs: $out"; exit 1; }
# The torn fragment stays as a line of its own (ignored by the reader);
# every complete row must match the uninterrupted run.
complete='^[0-9]+,"[^"]*",([^,]*,){11}1$'
diff <(grep -E "$complete" "$work/full/runs.csv" | sort) <(grep -E "$complete" "$work/cut/runs.csv" | sort)
echo "resume ok"
