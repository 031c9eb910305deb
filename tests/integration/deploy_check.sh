#!/bin/sh
# What of deploy/ can be checked on this machine (no systemd as PID 1, no
# container runtime, no cluster):
#  1. yamllint (strict) over deploy/ — compose, Kubernetes, kustomization, config;
#  2. systemd-analyze verify of the unit, with ExecStart/ExecStartPre pointed at
#     this build's binary (the only lines changed; verify needs the executable);
#  3. the deployed config file loads (--check-config), and a copy with an unknown
#     key or a wrong type is refused naming the key;
#  4. the Kubernetes manifests agree with that config (probe paths and port, the
#     mounted file is the config, requests set, non-root);
#  5. the Dockerfile's runtime stage installs the package of every shared library
#     the two binaries link (readelf NEEDED -> dpkg -S).
# Usage: deploy_check.sh SOURCE_DIR SERVER_BIN CLI_BIN OUTDIR [SANITIZED]
# (SANITIZED = 1: the binaries are an ASan/UBSan build, which links more
# libraries than the image's release build: step 5 is skipped.)
set -u
SRC=$1 SERVER=$2 CLI=$3 OUT=$4 SANITIZED=${5:-0}
mkdir -p "$OUT"
fail() { echo "FAIL: $*"; exit 1; }
CONFIG=$SRC/deploy/config/terraloc-server.yaml

# 1. YAML lint.
command -v yamllint >/dev/null || fail "yamllint not installed (scripts/setup installs it)"
yamllint -s -c "$SRC/deploy/.yamllint" "$SRC/deploy" || fail "yamllint"
echo "yamllint: ok"

# 2. systemd unit.
UNIT=$SRC/deploy/systemd/terraloc-server.service
n=$(grep -c '^Exec.*=/usr/bin/terraloc-server ' "$UNIT")
[ "$n" -eq 2 ] || fail "expected ExecStartPre and ExecStart on /usr/bin/terraloc-server, found $n"
sed "s|=/usr/bin/terraloc-server |=$SERVER |" "$UNIT" >"$OUT/terraloc-server.service"
[ "$(diff "$UNIT" "$OUT/terraloc-server.service" | grep -c '^>')" -eq 2 ] || fail "unit rewrite changed more than ExecStart*"
systemd-analyze verify "$OUT/terraloc-server.service" >"$OUT/verify.log" 2>&1 || { cat "$OUT/verify.log"; fail "systemd-analyze verify"; }
[ -s "$OUT/verify.log" ] && { cat "$OUT/verify.log"; fail "systemd-analyze verify printed warnings"; }
echo "systemd-analyze verify: ok"
grep -q '^Type=notify' "$UNIT" && grep -q '^User=terraloc' "$UNIT" && grep -q '^Restart=on-failure' "$UNIT" \
  && grep -q '^ProtectSystem=strict' "$UNIT" && grep -q '^NoNewPrivileges=yes' "$UNIT" || fail "unit lost notify/user/restart/hardening"
grep -q '^u *terraloc ' "$SRC/deploy/systemd/terraloc.sysusers.conf" || fail "sysusers entry"

# 3. The deployed configuration loads; broken copies are refused by key.
"$SERVER" --config "$CONFIG" --check-config >"$OUT/check.txt" 2>&1 || { cat "$OUT/check.txt"; fail "--check-config on $CONFIG"; }
grep -q '^configuration ok' "$OUT/check.txt" || fail "check-config summary"
cat "$OUT/check.txt"
sed 's/^status_interval_s: 30$/status_interval_s: 30\nstatus_intervall_s: 5/' "$CONFIG" >"$OUT/unknown-key.yaml"
"$SERVER" --config "$OUT/unknown-key.yaml" --check-config >"$OUT/unknown.txt" 2>&1 && fail "unknown key accepted"
grep -q 'status_intervall_s' "$OUT/unknown.txt" || { cat "$OUT/unknown.txt"; fail "error does not name the unknown key"; }
sed 's/^  workers: 2$/  workers: two/' "$CONFIG" >"$OUT/wrong-type.yaml"
cmp -s "$CONFIG" "$OUT/wrong-type.yaml" && fail "wrong-type edit did not apply"
"$SERVER" --config "$OUT/wrong-type.yaml" --check-config >"$OUT/wrong.txt" 2>&1 && fail "wrong type accepted"
grep -q 'workers' "$OUT/wrong.txt" || { cat "$OUT/wrong.txt"; fail "error does not name the key"; }
echo "config: ok (unknown key and wrong type refused by name)"

# 4. Kubernetes manifests against the config.
python3 - "$SRC" "$OUT/pod-start.sh" <<'PY' || fail "kubernetes manifests"
import sys, yaml
src = sys.argv[1]
cfg = yaml.safe_load(open(f"{src}/deploy/config/terraloc-server.yaml"))
kus = yaml.safe_load(open(f"{src}/deploy/kustomization.yaml"))
sts = yaml.safe_load(open(f"{src}/deploy/k8s/statefulset.yaml"))
svc = yaml.safe_load(open(f"{src}/deploy/k8s/service.yaml"))
gen = kus["configMapGenerator"][0]
assert gen["files"] == ["config/terraloc-server.yaml"], gen
assert sorted(kus["resources"]) == ["k8s/etcd.yaml", "k8s/service.yaml", "k8s/statefulset.yaml"], kus["resources"]
etcd = {d["kind"]: d for d in yaml.safe_load_all(open(f"{src}/deploy/k8s/etcd.yaml"))}
spec = sts["spec"]["template"]["spec"]
c = spec["containers"][0]
port = {p["name"]: p["containerPort"] for p in c["ports"]}["http"]
assert port == cfg["http"]["port"], (port, cfg["http"]["port"])
assert cfg["http"]["address"] == "0.0.0.0", "probes need the endpoint on the pod address"
assert c["readinessProbe"]["httpGet"]["path"] == "/readyz"
assert c["startupProbe"]["httpGet"]["path"] == "/readyz"
assert c["livenessProbe"]["httpGet"]["path"] == "/healthz"
mount = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}["config"]
assert c["command"] == ["/bin/sh", "-c"], c["command"]
script = c["args"][0]
words = script.split()
cfg_arg = words[words.index("--config") + 1]
assert cfg_arg == mount + "/terraloc-server.yaml", (cfg_arg, mount)
env = {e["name"]: e.get("value") for e in c["env"]}
assert env["REGIONS"] == str(sts["spec"]["replicas"]), (env["REGIONS"], sts["spec"]["replicas"])
# The servers' registry is the etcd Service of k8s/etcd.yaml, on its client port.
assert words[words.index("--coordinator") + 1] == '"$COORDINATOR"', script
esvc = etcd["Service"]
assert env["COORDINATOR"] == f"http://{esvc['metadata']['name']}:{esvc['spec']['ports'][0]['port']}", env["COORDINATOR"]
assert etcd["StatefulSet"]["spec"]["serviceName"] == esvc["metadata"]["name"]
open(sys.argv[2], "w").write(script + "\n")
vol = {v["name"]: v for v in spec["volumes"]}["config"]
assert vol["configMap"]["name"] == gen["name"]
assert sts["spec"]["serviceName"] == svc["metadata"]["name"] and svc["spec"]["clusterIP"] == "None"
assert c["resources"]["requests"]["cpu"] and c["resources"]["requests"]["memory"]
assert spec["securityContext"]["runAsNonRoot"] is True
assert c["securityContext"]["allowPrivilegeEscalation"] is False
print("kubernetes manifests: ok (probes on", port, "config mounted at", cfg_arg + ")")
PY

# The pod's start script, run by sh as in the container for pods 0 and 2 of
# 3: the real server must accept the arguments it builds (--check-config).
for n in 0 2; do
  sed "s|exec /usr/bin/terraloc-server|exec \"$SERVER\" --check-config --log-level warn|; s|/etc/terraloc-config/terraloc-server.yaml|$CONFIG|" \
    "$OUT/pod-start.sh" >"$OUT/pod-start-$n.sh"
  POD_NAME=terraloc-$n REGIONS=3 COORDINATOR=http://terraloc-etcd:2379 sh -x "$OUT/pod-start-$n.sh" >"$OUT/pod-$n.txt" 2>&1 || { cat "$OUT/pod-$n.txt"; fail "pod $n start script"; }
  want_backup=$(( (n + 1) % 3 ))
  grep -q -- "--own $n --backup $want_backup --coordinator http://terraloc-etcd:2379" "$OUT/pod-$n.txt" ||
    { cat "$OUT/pod-$n.txt"; fail "pod $n: not --own $n --backup $want_backup --coordinator ..."; }
  grep -q '^configuration ok' "$OUT/pod-$n.txt" || { cat "$OUT/pod-$n.txt"; fail "pod $n: server refused its arguments"; }
done
echo "pod start script: ok (terraloc-0 owns 0 backs up 1, terraloc-2 owns 2 backs up 0)"

# 5. Dockerfile runtime packages cover the binaries' NEEDED libraries.
if [ "$SANITIZED" = 1 ]; then
  echo "Dockerfile runtime packages: not checked (sanitized build; checked in the release build)"
  echo "ok"
  exit 0
fi
DOCKERFILE=$SRC/deploy/docker/Dockerfile
runtime=$(sed -n '/^FROM .* AS runtime/,$p' "$DOCKERFILE")
[ -n "$runtime" ] || fail "no runtime stage"
echo "$runtime" | grep -q '^USER terraloc' || fail "runtime stage does not drop to the terraloc user"
missing=""
for bin in "$SERVER" "$CLI"; do
  for so in $(readelf -d "$bin" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    case $so in libterraloc*|libc.so.*|libm.so.*|libgcc_s.so.*|ld-linux*) continue ;; esac
    file=$(ldd "$bin" | awk -v so="$so" '$1 == so {print $3}')
    [ -n "$file" ] || fail "$bin: $so not resolved"
    pkg=$(dpkg -S "$(realpath "$file")" 2>/dev/null | head -1 | cut -d: -f1)
    [ -n "$pkg" ] || fail "$so: no package owns $file"
    echo "$runtime" | grep -qw -- "$pkg" || missing="$missing $pkg($so)"
  done
done
[ -z "$missing" ] || fail "Dockerfile runtime stage lacks:$missing"
echo "Dockerfile runtime packages: ok"
echo "ok"
