#!/usr/bin/env bash
# Recordings served to a real browser: Debian's Chromium, headless, with its software WebGL
# (SwiftShader), opens the page that pfclab serves, and the screenshot must show the recording
# drawn with pfclab's layout: the time series and the field.
#
#   tests/web/browser.sh [PFCLAB] [OUT_DIR]
#
# PFCLAB defaults to target/release/pfclab (default features, which include `web`), OUT_DIR
# to target/web. Two ways of serving are checked, each on free ports of 127.0.0.1:
#   serve.png  `pfclab serve FILE.rrd`: a recording written before, opened by a browser that
#              connects after it was sent (as a student who arrives late);
#   live.png   `pfclab run --serve --save FILE.rrd`: the browser opens the page while pfclab
#              simulates, and gets the recording as it is made; the file written at the same
#              time is read back complete after SIGTERM has stopped the server;
#   app-0.png, app-1.png  `pfclab gui --serve` on a virtual display: the app's session in a
#              browser that stays open, before and after a recompute (a click on lesson 3).
# Prints the seconds from the start of Chromium to the viewer's start and to the settled
# picture, and the server's resident memory. Needs chromium, python3, ImageMagick's `convert`,
# and xvfb-run with xdotool for the app; as root on a machine with apt-get (CI) it installs
# what is missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
PFCLAB="${1:-target/release/pfclab}"
OUT="${2:-target/web}"
export RERUN_ANALYTICS=0

need=()
command -v chromium > /dev/null || need+=(chromium)
command -v convert > /dev/null || need+=(imagemagick)
command -v xvfb-run > /dev/null || need+=(xvfb xauth)
command -v xdotool > /dev/null || need+=(xdotool)
if [ ${#need[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get > /dev/null; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" > /dev/null
    else
        echo "tests/web/browser.sh needs: ${need[*]} (apt-get install ${need[*]})" >&2
        exit 1
    fi
fi

mkdir -p "$OUT"
WORK="$(mktemp -d)"
SERVER=""
cleanup() {
    if [ -n "$SERVER" ] && kill -0 "$SERVER" 2> /dev/null; then kill -KILL "$SERVER" 2> /dev/null || true; fi
    rm -rf "$WORK"
}
trap cleanup EXIT

# the URL that pfclab prints (its standard error, in LOG), within a minute
url_of() {
    for _ in $(seq 600); do
        u="$(grep -o 'http://127\.0\.0\.1:[0-9]*/?url=[^ ]*' "$1" | head -1 || true)"
        if [ -n "$u" ]; then echo "$u"; return 0; fi
        kill -0 "$SERVER" 2> /dev/null || { cat "$1" >&2; echo "pfclab stopped before it printed a URL" >&2; exit 1; }
        sleep 0.1
    done
    cat "$1" >&2
    echo "pfclab printed no URL within a minute" >&2
    exit 1
}

# the distinct colours of a region WxH+X+Y of a picture
colours() { convert "$1" -crop "$2" +repage -format %k info:; }

# the picture shows the recording drawn: the speeds' time series (top left) and the field
# φ̇(z, t) (bottom left) each hold many colours (lines and their anti-aliasing, the colour
# map); an empty view, the loading screen or an error page holds a handful
drawn() {
    local series field
    series="$(colours "$1" 540x170+15+60)"
    field="$(colours "$1" 680x130+5+495)"
    echo "  $(basename "$1"): $series colours in the time series, $field in the field"
    if [ "$series" -lt 100 ] || [ "$field" -lt 100 ]; then
        echo "$1 does not show the recording drawn (time series and field)" >&2
        exit 1
    fi
}

# SIGTERM, then the exit status must be 0 and the server must say it stopped (within 30 s)
stop() {
    kill -TERM "$SERVER"
    for _ in $(seq 300); do
        kill -0 "$SERVER" 2> /dev/null || break
        sleep 0.1
    done
    if kill -0 "$SERVER" 2> /dev/null; then echo "pfclab still runs 30 s after SIGTERM" >&2; exit 1; fi
    wait "$SERVER" || { cat "$1" >&2; echo "pfclab did not exit 0 after SIGTERM" >&2; exit 1; }
    grep -q "stopped serving" "$1" || { cat "$1" >&2; echo "pfclab did not say it stopped" >&2; exit 1; }
    SERVER=""
}

rss() { echo "$(($(awk '/VmRSS/ {print $2}' "/proc/$SERVER/status") / 1024)) MB"; }

echo "pfclab serve FILE.rrd: the browser connects after the recording was sent"
"$PFCLAB" run scenario1-tracking --no-timing --save "$WORK/run.rrd" --open-at-end > /dev/null 2>&1
"$PFCLAB" serve "$WORK/run.rrd" --web-port 0 --grpc-port 0 2> "$WORK/serve.log" &
SERVER=$!
URL="$(url_of "$WORK/serve.log")"
echo "  server before the browser: $(rss)"
echo "  times: $(python3 tests/web/screenshot.py "$URL" "$OUT/serve.png")"
echo "  server after the browser: $(rss)"
drawn "$OUT/serve.png"
stop "$WORK/serve.log"

echo "pfclab run --serve --save: the browser opens the page while pfclab simulates"
"$PFCLAB" run scenario1-tracking --no-timing --serve --save "$WORK/live.rrd" --open-at-end \
    --web-port 0 --grpc-port 0 > /dev/null 2> "$WORK/live.log" &
SERVER=$!
URL="$(url_of "$WORK/live.log")"
echo "  times: $(python3 tests/web/screenshot.py "$URL" "$OUT/live.png")"
grep -q "still serving" "$WORK/live.log" || { cat "$WORK/live.log" >&2; echo "run --serve did not finish its work" >&2; exit 1; }
echo "  server after the browser: $(rss)"
drawn "$OUT/live.png"
stop "$WORK/live.log"
"$PFCLAB" record --verify "$WORK/live.rrd" | sed 's/^/  /'

echo "pfclab gui --serve: the app's session, each recompute streamed to the browser"
# the app on a virtual display (its pid through exec); a click on lesson 3 is a recompute
xvfb-run -a -s "-screen 0 1600x1000x24" sh -c 'echo $$ > "$1"; shift; exec "$@"' app "$WORK/app.pid" \
    "$PFCLAB" gui scenario1-tracking --serve --web-port 0 --grpc-port 0 > /dev/null 2> "$WORK/app.log" &
XVFB=$!
for _ in $(seq 100); do [ -s "$WORK/app.pid" ] && break; sleep 0.1; done
SERVER="$(cat "$WORK/app.pid")"
URL="$(url_of "$WORK/app.log")"
session_drawn() {
    local resp pz
    resp="$(colours "$1" 560x400+20+60)"
    pz="$(colours "$1" 400x380+600+60)"
    echo "  $(basename "$1"): $resp colours in the time responses, $pz in the pole-zero map"
    if [ "$resp" -lt 100 ] || [ "$pz" -lt 50 ]; then
        echo "$1 does not show the session drawn (time responses, pole-zero map)" >&2
        exit 1
    fi
}
env_of() { tr '\0' '\n' < "/proc/$SERVER/environ" | grep "^$1=" | cut -d= -f2-; }
# the browser stays open: the click's recompute must reach it as a new picture
CLICK="DISPLAY='$(env_of DISPLAY)' XAUTHORITY='$(env_of XAUTHORITY)' xdotool mousemove 135 13 click 1 mousemove 800 990"
echo "  times: $(python3 tests/web/screenshot.py "$URL" "$OUT/app-0.png" --then "$CLICK" --then-out "$OUT/app-1.png")"
session_drawn "$OUT/app-0.png"
session_drawn "$OUT/app-1.png"
kill -TERM "$SERVER"
wait "$XVFB" 2> /dev/null || true
SERVER=""
echo "browser: the served recordings and the app's session are drawn (screenshots in $OUT)"
