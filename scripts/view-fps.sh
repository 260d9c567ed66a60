#!/usr/bin/env bash
# Frames per second of `cubeflect view` (the README's table): the default
# scene and the gallery, skipping on and off, each session FRAMES frames at
# the scene's own size, no vsync, overlay hidden; REPS rounds interleaved so
# the machine's drift falls on every setting alike. Prints each session's
# median frame time, then min / median / max over the rounds.
# Usage: scripts/view-fps.sh [BINARY] (default: target/debug/cubeflect, as `cargo run` builds it)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:-${CARGO_TARGET_DIR:-target}/debug/cubeflect}"
FRAMES="${FRAMES:-100}"
REPS="${REPS:-3}"
if [ -z "${DISPLAY:-}" ]; then
  exec xvfb-run -a -s "-screen 0 1280x1024x24" "$0" "$@"
fi
declare -A ms
settings=("default on" "default off" "gallery on" "gallery off")
for rep in $(seq "$REPS"); do
  for s in "${settings[@]}"; do
    read -r scene skip <<<"$s"
    flags=()
    if [ "$skip" = off ]; then flags+=(--no-skip); fi
    line=$("$BIN" view "scenes/$scene.toml" --frames "$FRAMES" --no-vsync --no-overlay "${flags[@]}" 2>&1 >/dev/null |
      grep "presented")
    median=$(sed -E 's/.*median ([0-9.]+) ms.*/\1/' <<<"$line")
    echo "round $rep: $scene, skipping $skip: median $median ms a frame"
    ms["$s"]+="$median "
  done
done
echo
echo "| scene | skipping | frame ms (min / median / max of $REPS sessions' medians) | fps at the median |"
echo "|---|---|---|---|"
for s in "${settings[@]}"; do
  read -r scene skip <<<"$s"
  # shellcheck disable=SC2086
  sorted=$(tr ' ' '\n' <<<"${ms[$s]}" | grep . | sort -g | tr '\n' ' ')
  read -r -a v <<<"$sorted"
  n=${#v[@]}
  med=${v[$((n / 2))]}
  fps=$(awk -v m="$med" 'BEGIN { printf "%.1f", 1000 / m }')
  echo "| $scene | $skip | ${v[0]} / $med / ${v[$((n - 1))]} | $fps |"
done
