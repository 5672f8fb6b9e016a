#!/usr/bin/env bash
# Regenerates the pictures the README shows, with the flags it quotes:
# assets/compare.png, assets/sweep.png, assets/orbit.png,
# assets/orbit-anim.png, assets/tessellate-sweep.png and assets/crease.png
# (Suzanne, from ../shared/meshes or $SHADELAB_MESHES). Frame times in them are this machine's, this run.
#
# usage: scripts/readme-assets.sh [--keep DIR]   (--keep: leave the sweep and
#                                                orbit folders, CSVs included, in DIR)
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
KEEP=
if [[ ${1:-} == --keep ]]; then KEEP=${2:?--keep needs a folder}; fi
cargo build --release --quiet
BIN=$ROOT/target/release/shadelab
WORK=${KEEP:-$(mktemp -d)}
mkdir -p "$WORK"
echo "== compare (the default scene)"
(cd "$WORK" && "$BIN" compare --quiet -o "$ROOT/assets/compare.png")
echo "== sweep (the default series, 512x512, 1 thread, 50 frames per row)"
"$BIN" sweep --quiet --out "$WORK/sweep" | tee "$WORK/sweep.txt"
cp "$WORK/sweep/sweep.png" assets/sweep.png
echo "== orbit (sphere:16x8 at 384x384, 90 steps)"
"$BIN" orbit --quiet --width 384 --height 384 --out "$WORK/orbit" | tee "$WORK/orbit.txt"
cp "$WORK/orbit/orbit.png" assets/orbit.png
echo "== orbit animation (sphere:16x8 at 256x256, flat, gouraud, phong and the reference)"
"$BIN" orbit --quiet --width 256 --height 256 --modes flat,gouraud,phong --anim-size 160 \
    --delay 70 --out "$WORK/orbit-anim" >/dev/null
cp "$WORK/orbit-anim/orbit-anim.png" assets/orbit-anim.png
echo "== sweep with a tessellated series (sphere:4x2 to sphere:32x16, 2 levels, gouraud and phong)"
"$BIN" sweep --quiet --meshes sphere:4x2,sphere:8x4,sphere:16x8,sphere:32x16 --tessellate 2 \
    --modes gouraud,phong --out "$WORK/tessellate" | tee "$WORK/tessellate.txt"
cp "$WORK/tessellate/sweep.png" assets/tessellate-sweep.png
MODELS=${SHADELAB_MESHES:-$ROOT/../shared/meshes}/models
if [[ -f $MODELS/suzanne.obj ]]; then
  echo "== crease sheet (Suzanne, 30 degrees)"
  "$BIN" crease --mesh "$MODELS/suzanne.obj" --crease 30 --width 384 --height 384 \
      --target -2.49,1.25,4.1 --eye -2.49,1.9,8.6 --light-dir 1,1,2 -o assets/crease.png
else
  echo "(no $MODELS/suzanne.obj: assets/crease.png left as it is)"
fi
ls -l assets/*.png
[[ -n $KEEP ]] || rm -rf "$WORK"
