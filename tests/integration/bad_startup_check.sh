#!/bin/sh
# terraloc-server refuses a bad map or configuration file at start: exits
# non-zero within seconds with a message naming the file and the problem
# (docs/RELIABILITY.md, "Bad input"). Usage: bad_startup_check.sh SERVER_BIN TERRALOC_BIN DDS OUTDIR
set -u
SERVER=$1 CLI=$2 DDS=$3 OUT=$4
mkdir -p "$OUT"
fail() { echo "FAIL: $*"; exit 1; }
"$CLI" map synth --network loop --length 1000 --out "$OUT/good.db" >/dev/null || fail "map synth"
size=$(stat -c %s "$OUT/good.db")
head -c $((size / 2)) "$OUT/good.db" >"$OUT/truncated.db"
cp "$OUT/good.db" "$OUT/corrupt.db"
# Overwrite 4 KiB in the second half with a pattern (profile blobs live there).
dd if=/dev/zero bs=1 count=4096 2>/dev/null | tr '\0' 'Z' |
  dd of="$OUT/corrupt.db" bs=1 seek=$((size * 3 / 4)) conv=notrunc 2>/dev/null
cp "$OUT/good.db" "$OUT/version.db"
sqlite3 "$OUT/version.db" "UPDATE meta SET value = '99' WHERE key = 'schema_version'" || fail "sqlite3"
cp "$OUT/good.db" "$OUT/checksum.db"
sqlite3 "$OUT/checksum.db" "UPDATE profiles SET samples = zeroblob(length(samples)) WHERE segment_id = 0 AND kind = 'pitch'" ||
  fail "sqlite3"
printf 'not a database\n' >"$OUT/text.db"
printf '{"sessions": {"workerz": 2}}\n' >"$OUT/unknown_key.json"
printf '{"input": {"max_gap_s": "long"}}\n' >"$OUT/wrong_type.json"
printf 'sessions:\n  workers: [1, 2\n' >"$OUT/bad_syntax.yaml"
printf '{"input": {"rate_limit_factor": 0.5}}\n' >"$OUT/bad_value.json"
# Hostile configuration documents: an alias that contains itself, a "billion
# laughs" (9 levels of 9 aliases: 387 million nodes once expanded), a negative
# time, a NaN, a directory, a device.
printf 'a: &a [*a]\n' >"$OUT/alias_cycle.yaml"
{
  printf 'l0: &l0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]\n'
  for i in 1 2 3 4 5 6 7 8; do
    p=$((i - 1))
    printf 'l%d: &l%d [*l%d, *l%d, *l%d, *l%d, *l%d, *l%d, *l%d, *l%d, *l%d]\n' $i $i $p $p $p $p $p $p $p $p $p
  done
} >"$OUT/laughs.yaml"
printf 'sessions:\n  inactivity_timeout_s: -10\n' >"$OUT/negative_timeout.yaml"
printf 'status_interval_s: nan\n' >"$OUT/nan_interval.yaml"
printf '{"sessions": {"max_sessions": -1}}\n' >"$OUT/negative_cap.json"
mkdir -p "$OUT/config_dir.yaml"
printf 'SQLite format 3\000' >"$OUT/state_bad.db"
head -c 8192 /dev/urandom >>"$OUT/state_bad.db"

# case | server arguments | text the message must contain
check() {
  name=$1 args=$2 want=$3
  # shellcheck disable=SC2086
  timeout 30 "$SERVER" --dds "$DDS" --no-http $args >"$OUT/$name.log" 2>&1
  rc=$?
  [ "$rc" -ne 0 ] || fail "$name: exit status 0"
  [ "$rc" -ne 124 ] || fail "$name: still running after 30 s"
  grep -qF -- "$want" "$OUT/$name.log" || fail "$name: message lacks '$want': $(cat "$OUT/$name.log")"
  echo "ok: $name -> exit $rc: $(grep -F -- "$want" "$OUT/$name.log" | head -1 | sed 's/^\[[^]]*\] \[[^]]*\] //')"
}
check map_missing "--map $OUT/none.db" "map '$OUT/none.db': no such file"
check map_truncated "--map $OUT/truncated.db" "map '$OUT/truncated.db': corrupt or truncated file"
check map_corrupt "--map $OUT/corrupt.db" "map '$OUT/corrupt.db'"
check map_checksum "--map $OUT/checksum.db" "checksum mismatch"
check map_version "--map $OUT/version.db" "unsupported schema_version '99'"
check map_not_sqlite "--map $OUT/text.db" "map '$OUT/text.db'"
check config_unknown_key "--config $OUT/unknown_key.json" "unknown key 'sessions.workerz'"
check config_wrong_type "--config $OUT/wrong_type.json" "key 'max_gap_s' has the wrong type"
check config_bad_yaml "--config $OUT/bad_syntax.yaml" "config '$OUT/bad_syntax.yaml': not valid YAML"
check config_bad_value "--config $OUT/bad_value.json" "input.rate_limit_factor"
# Under a 2 GB address-space limit: a configuration must not need more (not
# in the sanitizer build: ASan's shadow memory cannot run under such a limit).
# The subshell's failure is the script's.
VLIMIT=2000000
if ldd "$SERVER" 2>/dev/null | grep -q libasan; then VLIMIT=unlimited; fi
check_limited() { (ulimit -v "$VLIMIT" && check "$@") || exit 1; }
check_limited config_alias_cycle "--config $OUT/alias_cycle.yaml" "nested deeper than 32 levels"
check_limited config_billion_laughs "--config $OUT/laughs.yaml" "more than 10000 nodes"
check config_negative_timeout "--config $OUT/negative_timeout.yaml" "inactivity_timeout_s must be finite and >= 0"
check config_nan "--config $OUT/nan_interval.yaml" "key 'status_interval_s' must be a finite number, not nan"
check config_negative_cap "--config $OUT/negative_cap.json" "key 'max_sessions' must be an integer"
check config_directory "--config $OUT/config_dir.yaml" "not a regular file"
check config_device "--config /dev/zero" "not a regular file"
# Every number of a flag is checked, never ignored (a negative or NaN value was the "unset" default).
check flag_domain "--domain -1" "--domain"
check flag_domain_high "--domain 233" "--domain"
check flag_http_port "--http-port -1" "--http-port"
check flag_inactivity_nan "--inactivity-timeout nan" "--inactivity-timeout"
check flag_inactivity_negative "--inactivity-timeout -5" "--inactivity-timeout"
check flag_checkpoint_nan "--checkpoint-interval nan" "--checkpoint-interval"
check flag_regions "--regions -1" "--regions"
check flag_workers "--workers 0" "--workers"
check flag_log_level "--log-level bogus --map $OUT/none.db" "--log-level"
# A log level in capitals is a log level: the bad map is then reported.
check flag_log_level_case "--log-level WARN --map $OUT/none.db" "map '$OUT/none.db': no such file"
# --check-config opens the state database as the start would (read-only).
check check_config_state "--check-config --state-db $OUT/state_bad.db" "state database '$OUT/state_bad.db'"
# A state path that is a FIFO or a directory is refused, and never moved aside.
rm -f "$OUT/state.fifo"; mkfifo "$OUT/state.fifo"
check state_fifo "--state-db $OUT/state.fifo --state-move-aside" "state database '$OUT/state.fifo': not a regular file"
[ -p "$OUT/state.fifo" ] || fail "state_fifo: the FIFO was moved"
check state_directory "--state-db $OUT --state-move-aside" "not a regular file"
[ -d "$OUT" ] || fail "state_directory: the directory was moved"
echo "ok: every bad start refused ($DDS)"
