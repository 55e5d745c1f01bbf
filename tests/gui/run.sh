#!/usr/bin/env bash
# GUI test: a real Blender 4.3 window (Debian 13 "trixie" tree, Xvfb, llvmpipe), see shared/gui.md.
#
#   tests/gui/run.sh [OUT]      (as root; OUT defaults to build/gui)
#
# 1. builds the trixie tree with mmdebstrap when it is missing, cached OUTSIDE the repository in
#    $ANALYTIC_SURFACES_GUI_TREE (default /var/cache/analytic-surfaces/trixie), from the Debian
#    mirror this machine's apt sources already name;
# 2. builds the extension zip from this checkout with that Blender's own builder and installs it
#    like a user (`blender --command extension install-file`) into a fresh user folder;
# 3. runs tests/gui/gui_session.py in the window: adds an analytic torus through the Add menu with
#    real key presses (xdotool), starts the pick operator from the menu, clicks the torus at a
#    known pixel, checks the reported hit against the core's hit of that pixel's ray; F9 and the
#    redo panel re-run the pick with changed Action and Align to Normal; Tab is refused; Alt+D
#    makes a linked duplicate whose panel edit (typed) is shared; Ctrl+Wheel over Family turns a
#    sphere into a Klein bottle with that family's defaults; then it renders through Render ›
#    Render with Analytic (the engine's render job, shown in the Render window) and takes a
#    screenshot (ImageMagick `import`). Each step saves a screenshot.
#    Issue 11: I over Minor Radius keys it at frames 1 and 3 and the preview follows frame
#    changes (keyframe.png); F12 with the Analytic engine renders frame 3 (engine_f12.png);
# 4. runs the render-farm worker command line on the scene the session saved,
#    `blender -b scene.blend -E ANALYTIC -o //out/frame_#### -s 1 -e 3 -a`, and
#    tests/gui/check_frames.py on its three PNGs (differ, coverage grows with the keyed radius,
#    frame 3 is the window's F12 render).
#
# Exit 0: passed. Exit 1: failed. Exit 77: cannot run here (not root, no mmdebstrap/mirror, no
# chroot): the reason is printed, so CI reports it as SKIPPED, never silently.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
REPO=$PWD
OUT=$(realpath -m "${1:-build/gui}")
R=${ANALYTIC_SURFACES_GUI_TREE:-/var/cache/analytic-surfaces/trixie}
PACKAGES=blender,python3-numpy,xvfb,xauth,xdotool,imagemagick,libgl1-mesa-dri

skip() { echo "gui: SKIPPED: $*" >&2; exit 77; }

[ "$(id -u)" -eq 0 ] || skip "needs root (chroot, mount) to run Blender 4.3 from a Debian 13 tree"

mirror_url() {
  # The first Debian mirror in this machine's apt sources (deb822 or one-line format).
  local url=""
  if compgen -G "/etc/apt/sources.list.d/*.sources" >/dev/null; then
    url=$(awk 'tolower($1)=="uris:" {print $2; exit}' /etc/apt/sources.list.d/*.sources)
  fi
  if [ -z "$url" ] && [ -f /etc/apt/sources.list ]; then
    url=$(awk '$1=="deb" {for (i=2;i<=NF;i++) if ($i ~ /^(https?|file):/) {print $i; exit}}' \
      /etc/apt/sources.list)
  fi
  echo "$url"
}

if [ ! -x "$R/usr/bin/blender" ] || ! chroot "$R" python3 -c "import numpy" 2>/dev/null; then
  if ! command -v mmdebstrap >/dev/null; then
    # A new machine's package lists may be empty until the first `apt-get update`.
    apt-get install -y mmdebstrap >/dev/null 2>&1 \
      || { apt-get update >/dev/null 2>&1 && apt-get install -y mmdebstrap >/dev/null 2>&1; } \
      || skip "mmdebstrap is not installed and apt-get could not install it"
  fi
  URL=$(mirror_url)
  [ -n "$URL" ] || skip "no Debian mirror found in /etc/apt/sources.list{,.d}"
  echo "gui: building the trixie tree in $R from $URL (about 1.3 GB, once)"
  rm -rf "$R.partial"
  mkdir -p "$(dirname "$R")"
  mmdebstrap --variant=apt --include="$PACKAGES" trixie "$R.partial" "$URL" \
    || skip "mmdebstrap could not build the trixie tree (no network to the mirror?)"
  rm -rf "$R"
  mv "$R.partial" "$R"
fi

ln -sf /proc/self/mounts "$R/etc/mtab"   # else: "could not get a list of mounted file-systems"
mounted=()
cleanup() {
  sleep 1  # Xvfb may still hold /dev for a moment
  for m in "${mounted[@]}"; do umount -l "$m" 2>/dev/null || true; done
}
trap cleanup EXIT
mountpoint -q "$R/proc" || { mount -t proc proc "$R/proc"; mounted+=("$R/proc"); }
mountpoint -q "$R/dev" || { mount --bind /dev "$R/dev"; mounted+=("$R/dev"); }

# A fresh copy of the checkout and a fresh Blender user folder; the Mesa shader cache is kept.
rm -rf "$R/ci/src" "$R/ci/dist" "$R/ci/bhome" "$R/ci/out"
mkdir -p "$R/ci/src" "$R/ci/dist" "$R/ci/bhome" "$R/ci/out" "$R/ci/home"
git ls-files -z --cached --others --exclude-standard \
  | tar --null -T - --ignore-failed-read -cf - 2>/dev/null | tar -xf - -C "$R/ci/src"
B=(chroot "$R" env HOME=/ci/home LANG=C.UTF-8 BLENDER_USER_RESOURCES=/ci/bhome)
"${B[@]}" blender --command extension build --source-dir /ci/src --output-dir /ci/dist \
  > "$R/ci/out/build.log" 2>&1 || { cat "$R/ci/out/build.log"; echo "gui: FAILED: extension build"; exit 1; }
ZIP=$(cd "$R/ci/dist" && ls *.zip | head -1)
"${B[@]}" blender --command extension install-file -r user_default -e "/ci/dist/$ZIP" \
  > "$R/ci/out/install.log" 2>&1 || { cat "$R/ci/out/install.log"; echo "gui: FAILED: install"; exit 1; }

rc=0
timeout 240 "${B[@]}" xvfb-run -a -s "-screen 0 1280x800x24" \
  blender -p 0 0 1280 800 --python /ci/src/tests/gui/gui_session.py \
  > "$R/ci/out/blender.log" 2>&1 || rc=$?
mkdir -p "$OUT"
# Only this run's files: a failure.png left from an earlier failed run would mislead.
rm -f "$OUT"/*.png "$OUT"/*.log "$OUT/result.json"
cp -r "$R/ci/out/." "$OUT/"
grep '^\[gui\]' "$OUT/blender.log" || true
if [ "$rc" -ne 0 ] || [ ! -f "$OUT/result.json" ]; then
  tail -40 "$OUT/blender.log"
  echo "gui: FAILED (exit $rc); log and screenshots in $OUT" >&2
  exit 1
fi
python3 - "$OUT/result.json" <<'PY'
import json, sys
result = json.load(open(sys.argv[1]))
print(json.dumps(result, indent=1))
sys.exit(0 if result.get("passed") else 1)
PY

# 4. The render-farm worker command line on the scene the session saved (its torus's Minor
#    Radius keyed at frames 1 and 3), with the extension installed like a user: three PNGs that
#    differ, coverage growing with the radius (tests/gui/check_frames.py).
[ -f "$R/ci/out/scene.blend" ] || { echo "gui: FAILED: the session saved no scene.blend" >&2; exit 1; }
rm -rf "$R/ci/out/out"
frc=0
timeout 120 "${B[@]}" blender -b /ci/out/scene.blend -E ANALYTIC -o //out/frame_#### -s 1 -e 3 -a \
  > "$R/ci/out/farm.log" 2>&1 || frc=$?
timeout 60 "${B[@]}" blender -b --factory-startup --python /ci/src/tests/gui/check_frames.py \
  -- /ci/out/out /ci/out/farm.json /ci/out/result.json > "$R/ci/out/farm_check.log" 2>&1 || frc=${frc/#0/$?}
cp -r "$R/ci/out/." "$OUT/"
grep -E '^\[farm\]|Analytic .* (done|cancelled)|Error|Traceback' "$OUT/farm.log" "$OUT/farm_check.log" || true
if [ "$frc" -ne 0 ] || ! grep -q '"passed": true' "$OUT/farm.json" 2>/dev/null; then
  tail -20 "$OUT/farm.log"; cat "$OUT/farm_check.log"
  echo "gui: FAILED: blender -b scene.blend -E ANALYTIC -o //out/frame_#### -s 1 -e 3 -a (exit $frc)" >&2
  exit 1
fi
echo "gui: PASSED; screenshots in $OUT (screenshot.png, keyframe.png, engine_f12.png)"
