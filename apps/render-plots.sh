#!/usr/bin/env bash
# Review step (not a test): renders every SVG plot in DIR to PNG so a person can
# look at it. Usage: apps/render-plots.sh DIR [WIDTH_PX]
# The PNGs go into a fresh private temporary folder (mktemp -d); their paths are
# printed one a line, the folder last on stderr. Needs rsvg-convert (Debian
# librsvg2-bin, installed by .ci/setup). Remove the folder when done.
set -euo pipefail
if [ $# -lt 1 ] || [ ! -d "$1" ]; then
  echo "usage: $0 DIR [WIDTH_PX]   (DIR: a folder holding .svg plots, e.g. a calibrate --out folder)" >&2
  exit 2
fi
command -v rsvg-convert >/dev/null || { echo "$0: rsvg-convert not found (apt-get install librsvg2-bin)" >&2; exit 3; }
dir=$1
width=${2:-1000}
out=$(mktemp -d "${TMPDIR:-/tmp}/seedsim-plots.XXXXXX")
shopt -s nullglob
n=0
for svg in "$dir"/*.svg; do
  png="$out/$(basename "${svg%.svg}").png"
  rsvg-convert --width "$width" --keep-aspect-ratio --background-color white -o "$png" "$svg"
  echo "$png"
  n=$((n + 1))
done
[ "$n" -gt 0 ] || { echo "$0: no .svg files in $dir" >&2; rmdir "$out"; exit 3; }
echo "$0: $n plots rendered into $out" >&2
