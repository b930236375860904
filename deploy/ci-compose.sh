#!/usr/bin/env bash
# The compose stack, proven: deploy/compose.yaml under Debian's docker-compose with three
# action reflectors, the Groceries task run from the host against a simulated phone on the
# host (through the host's adb server) with reflection on every step, one action-reflector
# container killed mid-task, and `down -v` leaving nothing behind.
#
# Needs root (it installs docker.io, docker-compose and debootstrap and starts dockerd when
# none runs) and the workspace's debug binaries (`cargo build --workspace`). No registry:
# the base image is made with debootstrap and the image takes the binaries built outside it
# (the Dockerfile's `prebuilt` stage). Everything listens on loopback (host networking).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/debug"
started=$(date +%s)
say() { echo "[ci-compose $(( $(date +%s) - started ))s] $*"; }
fail() { echo "FAILED: ci-compose: $*" >&2; exit 1; }

for b in mobileuse mobileuse-device-bridge mobileuse-operator mobileuse-reflector \
         mobileuse-progressor mobileuse-explorer mobileuse-recorder mobileuse-scripted-model simphone; do
    [ -x "$BIN/$b" ] || fail "$BIN/$b is missing; run \`cargo build --workspace\` first"
done

# --- Docker, docker-compose, debootstrap --------------------------------------------------
need=()
command -v dockerd >/dev/null || need+=(docker.io)
command -v docker-compose >/dev/null || need+=(docker-compose)
command -v debootstrap >/dev/null || need+=(debootstrap)
if [ ${#need[@]} -gt 0 ]; then
    say "installing ${need[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
DOCKER=/usr/bin/docker
[ -x "$DOCKER" ] || DOCKER=$(command -v docker)
if ! "$DOCKER" info >/dev/null 2>&1; then
    say "starting dockerd"
    (dockerd --bridge=none --iptables=false >/tmp/ci-compose-dockerd.log 2>&1 &)
    for _ in $(seq 60); do "$DOCKER" info >/dev/null 2>&1 && break; sleep 0.5; done
    "$DOCKER" info >/dev/null 2>&1 || fail "dockerd did not start; see /tmp/ci-compose-dockerd.log"
fi

WORK=$(mktemp -d /tmp/ci-compose.XXXXXX)
PROJECT=mobileuse-ci-$$
COMPOSE=(docker-compose -p "$PROJECT" -f deploy/compose.yaml)
pids=()
cleanup() {
    set +e
    "${COMPOSE[@]}" down -v --remove-orphans >/dev/null 2>&1
    # The image is made again on every run (half a GB); the debootstrap base is kept.
    "$DOCKER" image rm -f mobileuse:ci >/dev/null 2>&1
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
    [ -n "${ADB_PORT:-}" ] && adb -P "$ADB_PORT" kill-server >/dev/null 2>&1
    rm -rf "$WORK"
}
trap cleanup EXIT

# --- The image: a debootstrap base and the prebuilt binaries -------------------------------
if ! "$DOCKER" image inspect mobileuse-base >/dev/null 2>&1; then
    say "making the base image (debootstrap --variant=minbase bookworm)"
    debootstrap --variant=minbase bookworm "$WORK/rootfs" http://deb.debian.org/debian \
        >"$WORK/debootstrap.log" 2>&1 || { tail -5 "$WORK/debootstrap.log"; fail "debootstrap"; }
    tar -C "$WORK/rootfs" -c . | "$DOCKER" import - mobileuse-base >/dev/null
    rm -rf "$WORK/rootfs"
fi
say "building the image from the debug binaries"
mkdir -p "$WORK/context/bin"
for b in mobileuse mobileuse-device-bridge mobileuse-operator mobileuse-reflector \
         mobileuse-progressor mobileuse-explorer mobileuse-recorder; do
    strip --strip-debug -o "$WORK/context/bin/$b" "$BIN/$b"
done
"$DOCKER" build -q -f deploy/Dockerfile --target prebuilt --build-arg BASE=mobileuse-base \
    -t mobileuse:ci "$WORK/context" >/dev/null

# --- The host side: adb server, simulated phone, scripted model -----------------------------
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
ADB_PORT=$(free_port); SIM_PORT=$(free_port); ROUTER_PORT=$(free_port)
SERIAL="127.0.0.1:$SIM_PORT"
adb -P "$ADB_PORT" start-server >/dev/null 2>&1
"$BIN/simphone" --listen "$SERIAL" >"$WORK/simphone.log" 2>&1 & pids+=($!)
for _ in $(seq 50); do grep -q listening "$WORK/simphone.log" && break; sleep 0.2; done
adb -P "$ADB_PORT" connect "$SERIAL" >/dev/null
RUST_LOG=warn "$BIN/mobileuse-scripted-model" --script deploy/examples/groceries-script.json \
    --listen 127.0.0.1:0 >"$WORK/model.addr" 2>"$WORK/model.log" & pids+=($!)
for _ in $(seq 50); do [ -s "$WORK/model.addr" ] && break; sleep 0.2; done
MODEL_URL="http://$(head -n1 "$WORK/model.addr")/v1"

# --- The stack --------------------------------------------------------------------------------
export MOBILEUSE_IMAGE=mobileuse:ci
export MOBILEUSE_ROUTER_LISTEN="tcp/127.0.0.1:$ROUTER_PORT"
export MOBILEUSE_ROUTER="tcp/127.0.0.1:$ROUTER_PORT"
export MOBILEUSE_BUS_ROOT="ci$$"
export MOBILEUSE_ADB_SERVER="127.0.0.1:$ADB_PORT"
export MOBILEUSE_MODEL_URL="$MODEL_URL" MOBILEUSE_MODEL=qwen2.5-vl-scripted
export RUST_LOG="info,mobileuse_reflectors=debug"
say "docker-compose up --scale action-reflector=3"
"${COMPOSE[@]}" up -d --no-build --scale action-reflector=3 >"$WORK/up.log" 2>&1 \
    || { cat "$WORK/up.log"; fail "docker-compose up"; }
CLI=("$BIN/mobileuse" --connect "$MOBILEUSE_ROUTER" --bus-root "$MOBILEUSE_BUS_ROOT")
unset RUST_LOG
for _ in $(seq 60); do
    "${CLI[@]}" --wait 2 devices 2>/dev/null | grep -q "$SERIAL" && break
    sleep 1
done
"${CLI[@]}" --wait 5 devices | grep -q "$SERIAL" || { "${COMPOSE[@]}" logs --tail 20; fail "the bridge in its container never served $SERIAL"; }

# --- The task, one action reflector killed mid-way ---------------------------------------------
say "running the Groceries task (theta 0: every step reflected)"
"${CLI[@]}" run --device "$SERIAL" --theta 0 --max-steps 20 \
    "Create a note titled Groceries with milk and eggs" >"$WORK/run.log" 2>&1 &
run_pid=$!
for _ in $(seq 300); do grep -Eq "^step +3 " "$WORK/run.log" && break; sleep 0.1; done
victim=$("${COMPOSE[@]}" ps -q action-reflector | head -n1)
"$DOCKER" kill "$victim" >/dev/null
say "killed action-reflector container ${victim:0:12} after step 3"
if ! wait "$run_pid"; then
    cat "$WORK/run.log"; "${COMPOSE[@]}" logs --tail 30 operator; fail "the task did not succeed"
fi
adb -P "$ADB_PORT" -s "$SERIAL" shell simctl state | python3 -c '
import json, sys
notes = json.load(sys.stdin)["notes"]
sys.exit(0 if any(n.get("title") == "Groceries" and n.get("body") == "milk and eggs" for n in notes) else 1)
' || fail "no Groceries note with milk and eggs on the phone"
steps=$(grep -cE "^step +[0-9]+ " "$WORK/run.log" || true)
# The distinct instance names in "reflection made" lines of every action-reflector container.
answered=$(for c in $( ("${COMPOSE[@]}" ps -q action-reflector; echo "$victim") | sort -u); do
    "$DOCKER" logs "$c" 2>&1 | sed 's/\x1b\[[0-9;]*m//g' | grep "reflection made" \
        | grep -o 'instance=[^ ]*'
done | sort -u | wc -l)
[ "$answered" -ge 3 ] || fail "only $answered distinct action-reflector instances answered (want 3)"
say "task succeeded ($steps step lines), $answered action-reflector instances answered"

# --- Down leaves nothing behind ------------------------------------------------------------------
"${COMPOSE[@]}" down -v --remove-orphans >/dev/null 2>&1
label="label=com.docker.compose.project=$PROJECT"
left="$("$DOCKER" ps -aq --filter "$label")$("$DOCKER" volume ls -q --filter "$label")$("$DOCKER" network ls -q --filter "$label")"
[ -z "$left" ] || fail "docker-compose down left: $left"
say "down: no container, volume or network left; passed"
