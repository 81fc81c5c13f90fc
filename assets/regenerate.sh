#!/usr/bin/env bash
# Makes every picture that README.md and the guide (docs/src) show, from the commands that
# produce them, so that no picture can go stale:
#
#   assets/regenerate.sh [OUT_DIR] [PFCLAB]
#
# OUT_DIR defaults to assets/ (the pictures are replaced in place); PFCLAB to
# target/release/pfclab. Run it from the repository root after `cargo build --release`.
# Needs: xvfb-run, xdotool and Mesa (the app on a virtual display), `rerun` 0.36.3 on PATH
# (pip install rerun-sdk==0.36.3) with a Vulkan driver (Mesa's lavapipe: mesa-vulkan-drivers)
# for the viewer's screenshots, ImageMagick's `convert` for the one composed picture, and the
# Python module with matplotlib (`pip install './python[test]'`) in $PFCLAB_PYTHON (default
# python3) for the Python example's figure, and Chromium for the page that `pfclab serve`
# serves (tests/web/browser.sh, which installs it as root with apt-get).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-assets}"
PFCLAB="${2:-target/release/pfclab}"
mkdir -p "$OUT" out
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
export RERUN_ANALYTICS=0

# the virtual display is the app's window size (1600 × 1000), so the screenshot is the window
app() { xvfb-run -a -s "-screen 0 1600x1000x24" "$PFCLAB" gui "$@"; }
# the Rerun viewer on a recording, its window saved once the recording is loaded. Once the
# window is up the pointer is moved to its edge (xdotool), so that no view shows a hover
# tooltip; RUST_LOG=error keeps the viewer's notices (software renderer, container) out of
# the picture. The viewer may exit non-zero after it has saved the picture; the picture is
# what counts.
viewer() {
  rm -f "$2"
  RUST_LOG=error WGPU_BACKEND=vulkan xvfb-run -a -s "-screen 0 1600x1000x24" \
    bash -c '(sleep 3; xdotool mousemove 1599 560) & exec rerun "$1" --screenshot-to "$2"' viewer "$1" "$2" \
    > "$WORK/viewer.log" 2>&1 || true
  test -s "$2" || { tail -20 "$WORK/viewer.log" >&2; echo "the Rerun viewer made no picture of $1" >&2; exit 1; }
  shrink "$2" 1100
}
# pictures are stored at the width a page shows them, to keep the repository small
shrink() { convert "$1" -resize "$2"x "$1.tmp.png" && mv "$1.tmp.png" "$1"; }

echo "figures (pfclab figures)"
"$PFCLAB" figures paper scenario1-long --out "$WORK/figs" > /dev/null
cp "$WORK/figs/fig04-pi-root-locus.png" "$OUT/fig04-pi-root-locus.png"
cp "$WORK/figs/fig11-scenario1-long-transients.png" "$OUT/fig11-scenario1-long.png"

echo "the Python example (python/examples/spillover.py)"
"${PFCLAB_PYTHON:-python3}" python/examples/spillover.py "$OUT/python-spillover.png" > /dev/null
shrink "$OUT/python-spillover.png" 1100

echo "the app (pfclab gui --screenshot)"
app scenario1-tracking --screenshot "$OUT/gui.png"
shrink "$OUT/gui.png" 1200
app scenario1-long --screenshot "$OUT/gui-spillover.png"
shrink "$OUT/gui-spillover.png" 1200
# the Rerun group while the session is served (opened by --serve), cut out of the window
app scenario1-tracking --serve --screenshot "$WORK/gui-serve.png" 2> /dev/null
convert "$WORK/gui-serve.png" -crop 450x370+0+350 +repage "$OUT/gui-serve.png"
for n in 1 2 3 4 5 6 7; do
  app --lesson "$n" --present --screenshot "$OUT/lesson-$n.png"
  shrink "$OUT/lesson-$n.png" 1200
done

echo "recordings in the Rerun viewer"
# --open-at-end: the recording opens at its last time, the state a picture should show
"$PFCLAB" run scenario1-tracking --no-timing --save "$WORK/run.rrd" --open-at-end > /dev/null
viewer "$WORK/run.rrd" "$OUT/rerun-run.png"
"$PFCLAB" analyze paper --no-timing --save "$WORK/analysis.rrd" --open-at-end > /dev/null
viewer "$WORK/analysis.rrd" "$OUT/rerun-analysis.png"
"$PFCLAB" run scenario3-robustness --no-timing --save "$WORK/scenario3.rrd" --open-at-end > /dev/null
viewer "$WORK/scenario3.rrd" "$OUT/rerun-scenario3.png"
"$PFCLAB" run scenario1-long --no-timing --save "$WORK/spillover.rrd" --open-at-end > /dev/null
viewer "$WORK/spillover.rrd" "$OUT/rerun-spillover.png"
# the stick–slip cycle of PI with k_P = 2·10⁵: the state at 36 s beside the state at 40.5 s
for t in 36 40.5; do
  "$PFCLAB" run pi-kp2e5 --no-timing --t-end "$t" --save "$WORK/stick-$t.rrd" --open-at-end > /dev/null
  viewer "$WORK/stick-$t.rrd" "$WORK/stick-$t.png"
done
convert "$WORK/stick-36.png" "$WORK/stick-40.5.png" +append "$OUT/rerun-stick-slip.png"

echo "the atlas in the Rerun viewer"
"$PFCLAB" atlas scenario1-tracking --grid tau_st=0.2:3:15 --grid J2=0.2:3:29 --rtol 1e-4 --atol 1e-5 \
  --quiet --out "$WORK/atlas.jsonl" --save "$WORK/atlas.rrd" > /dev/null
viewer "$WORK/atlas.rrd" "$OUT/atlas.png"

echo "a recording served to a browser (pfclab serve, headless Chromium)"
tests/web/browser.sh "$PFCLAB" "$WORK/web" > "$WORK/web.log" || { cat "$WORK/web.log" >&2; exit 1; }
cp "$WORK/web/serve.png" "$OUT/web-viewer.png"
shrink "$OUT/web-viewer.png" 1100

# every picture is a complete PNG
for f in "$OUT"/*.png; do
  head -c 8 "$f" | od -An -tx1 | grep -q "89 50 4e 47 0d 0a 1a 0a" || { echo "not a PNG: $f" >&2; exit 1; }
done
echo "pictures in $OUT: $(ls "$OUT"/*.png | wc -l)"
