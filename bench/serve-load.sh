#!/usr/bin/env bash
# A lecture hall's load on a served session, on loopback, bounded (it stops by itself):
#
#   bench/serve-load.sh [PFCLAB] [CLIENTS] [OUT.md]
#
# PFCLAB defaults to target/release/pfclab, CLIENTS to 30, OUT.md to bench/SERVE-LOAD.md.
# CLIENTS subscribers read the recordings' stream as Rerun's web viewer does (gRPC-web:
# bench/serve-load.py); one of them hangs up mid-stream. Three measurements:
#   1. the app's slider → drawn latency (`pfclab bench --gui --serve`: the real App, its
#      session streamed to its server) without clients, then with CLIENTS of them;
#   2. that every client that stayed got every message, the one that hung up included;
#   3. the memory of `pfclab serve` holding recordings larger than its --memory-limit,
#      before, while and after CLIENTS clients read it.
set -euo pipefail
cd "$(dirname "$0")/.."
PFCLAB="${1:-target/release/pfclab}"
CLIENTS="${2:-30}"
OUT="${3:-bench/SERVE-LOAD.md}"
REPS="${REPS:-60}"
export RERUN_ANALYTICS=0
WORK="$(mktemp -d)"
PIDS=()
cleanup() {
    for p in "${PIDS[@]}"; do kill -KILL "$p" 2> /dev/null || true; done
    rm -rf "$WORK"
}
trap cleanup EXIT

# the gRPC port in the URL that pfclab printed to LOG, within a minute
grpc_port() {
    for _ in $(seq 600); do
        p="$(grep -o '%3A[0-9]*%2Fproxy' "$1" | head -1 | sed 's/%3A//; s/%2Fproxy//' || true)"
        if [ -n "$p" ]; then echo "$p"; return 0; fi
        sleep 0.1
    done
    cat "$1" >&2
    echo "no URL within a minute" >&2
    exit 1
}
# the median "plots" latency (slider → time responses and field drawn) of a bench table row
plots_med() { awk -v d="$2" '$1 == d {print $5}' "$1"; }
anon_mb() { awk '/RssAnon/ {printf "%.0f", $2 / 1024}' "/proc/$1/status"; }

BENCH=(bench --gui scenario1-tracking --n 100 --reps "$REPS")
SERVE=(--serve --web-port 0 --grpc-port 0)
ROUNDS="${ROUNDS:-3}"
# rounds of three, interleaved (the machine's noise falls on each alike): the app not served,
# served without clients, served while CLIENTS clients read its session
for r in $(seq "$ROUNDS"); do
    echo "1.$r the app's latency: not served, served without clients, served to $CLIENTS clients"
    "$PFCLAB" "${BENCH[@]}" > "$WORK/plain-$r.txt" 2> /dev/null
    "$PFCLAB" "${BENCH[@]}" "${SERVE[@]}" > "$WORK/alone-$r.txt" 2> "$WORK/alone-$r.err"
    "$PFCLAB" "${BENCH[@]}" "${SERVE[@]}" > "$WORK/load-$r.txt" 2> "$WORK/load-$r.err" &
    B=$!
    PIDS+=("$B")
    G="$(grpc_port "$WORK/load-$r.err")"
    /usr/bin/time -f "%U %S" -o "$WORK/app-clients-$r.cpu" python3 bench/serve-load.py --port "$G" \
        --clients "$CLIENTS" --seconds 600 --until-pid "$B" --drop-after-bytes 20000 > "$WORK/app-clients-$r.json"
    wait "$B"
done

echo "2. pfclab serve of recordings larger than its memory limit"
"$PFCLAB" run scenario1-long --no-timing --save "$WORK/long.rrd" > /dev/null 2>&1
"$PFCLAB" run scenario3-robustness --no-timing --save "$WORK/s3.rrd" > /dev/null 2>&1
"$PFCLAB" run scenario1-tracking --no-timing --save "$WORK/s1.rrd" > /dev/null 2>&1
# the server alone: the same files, nothing kept (--memory-limit 0)
"$PFCLAB" serve "$WORK/long.rrd" "$WORK/s3.rrd" "$WORK/s1.rrd" --memory-limit 0 --web-port 0 --grpc-port 0 \
    2> "$WORK/serve0.err" &
S=$!
PIDS+=("$S")
grpc_port "$WORK/serve0.err" > /dev/null
sleep 2
nothing="$(anon_mb "$S")"
kill -TERM "$S"
wait "$S"
LIMIT=16MB
"$PFCLAB" serve "$WORK/long.rrd" "$WORK/s3.rrd" "$WORK/s1.rrd" --memory-limit "$LIMIT" \
    --web-port 0 --grpc-port 0 2> "$WORK/serve.err" &
S=$!
PIDS+=("$S")
G="$(grpc_port "$WORK/serve.err")"
grep -q "serving 3 recordings" "$WORK/serve.err" || sleep 2
files_mb="$(du -cm "$WORK"/*.rrd | tail -1 | cut -f1)"
before="$(anon_mb "$S")"
python3 bench/serve-load.py --port "$G" --clients "$CLIENTS" --seconds 20 --drop-after-bytes 1000000 \
    > "$WORK/serve-clients.json" &
L=$!
peak="$before"
while kill -0 "$L" 2> /dev/null; do
    m="$(anon_mb "$S")"
    [ "$m" -gt "$peak" ] && peak="$m"
    sleep 0.2
done
wait "$L"
after="$(anon_mb "$S")"
kill -TERM "$S"
wait "$S"

summary() {
    python3 - "$1" "${2:-NOT the same}" << 'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
stayed = [c for c in d["per_client"] if c["client"] >= d["hung_up"]]
first = sorted(c["first_message_s"] for c in stayed if c["first_message_s"] is not None)
print(f'{d["clients"]} clients for {d["seconds"]} s; {d["hung_up"]} hung up ('
      + "; ".join(c["why"] for c in d["per_client"] if c["client"] < d["hung_up"]) + "); "
      + f'the {len(stayed)} others each got {", ".join(map(str, d["messages_of_those_that_stayed"]))} messages'
      + f' ({"all the same" if d["every_one_that_stayed_got_the_same"] else sys.argv[2]}), '
      + f'{round(sum(c["bytes"] for c in stayed) / len(stayed) / 1e6, 1)} MB each; first message after '
      + f'{first[0]} … {first[-1]} s')
EOF
}

# the medians of one kind of run over the rounds, and their median
meds() { for r in $(seq "$ROUNDS"); do plots_med "$WORK/$1-$r.txt" "$2"; done | paste -sd' '; }
median() { python3 -c "import statistics, sys; print(statistics.median(float(x) for x in sys.argv[1:]))" $1; }
change() { python3 -c "print(f'{100 * (float(\"$2\") / float(\"$1\") - 1):+.0f} %')"; }
row() {
    local p a l
    p="$(meds plain "$1")"; a="$(meds alone "$1")"; l="$(meds load "$1")"
    echo "| $1 | $(median "$p") ms ($p) | $(median "$a") ms ($a) | $(median "$l") ms ($l) | $(change "$(median "$a")" "$(median "$l")") | $(change "$(median "$p")" "$(median "$l")") |"
}
{
    echo "# A lecture hall's load on a served session"
    echo
    echo 'Generated by `bench/serve-load.sh` (do not edit by hand: run it again).'
    echo
    echo "- date: $(date -u '+%Y-%m-%d %H:%M UTC')"
    echo "- commit: $(git rev-parse HEAD 2> /dev/null || echo unknown)"
    echo "- machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo); the clients run on it too (loopback)"
    echo "- clients: $CLIENTS, each reading the recordings' stream as Rerun's web viewer does (gRPC-web, \`bench/serve-load.py\`); drawing is left out"
    echo
    echo "## The app's latency (slider → time responses and field drawn)"
    echo
    echo "\`pfclab ${BENCH[*]}\` (the real App, headless; the median of $REPS k_fr moves), $ROUNDS rounds:"
    echo "not served, served (\`${SERVE[*]}\`) without clients, and served while $CLIENTS clients read the"
    echo "session; the median of the rounds, each round's median in brackets."
    echo
    echo "| tolerances while dragging | not served | served, no client | served, $CLIENTS clients | clients' cost | serving's cost |"
    echo "|---|---|---|---|---|---|"
    row preview
    row accurate
    echo
    echo "Clients, last round: $(summary "$WORK/app-clients-$ROUNDS.json" "up to the bench's exit, which closes the server with the last messages in flight"); they used $(awk '{print $1 + $2}' "$WORK/app-clients-$ROUNDS.cpu") s"
    echo "of CPU (of the machine's $(nproc) cores, beside the app)."
    echo
    echo "## The server's memory"
    echo
    echo "\`pfclab serve\` of three recordings ($files_mb MB on disk) with \`--memory-limit $LIMIT\`: resident"
    echo "anonymous memory (the server's history and buffers; the web viewer's files are in the binary) before the"
    echo "clients ${before} MB, at most ${peak} MB while they read, ${after} MB after them; with \`--memory-limit 0\`"
    echo "(nothing kept for late joiners) ${nothing} MB."
    echo
    echo "Clients: $(summary "$WORK/serve-clients.json")."
} > "$OUT"
cat "$OUT"
