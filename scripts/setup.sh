#!/usr/bin/env bash
# Installs everything cubeflect needs on a fresh Debian 12 (bookworm) machine:
# the Vulkan loader, the Khronos validation layer, Mesa's lavapipe (pinned to the
# bookworm-backports build, whose multiview is correct) and the tools that
# shaderc's build-from-source needs (cmake, python3, g++). Safe to run again.
set -euo pipefail

# The lavapipe build the tests are written against. Newer point releases of
# the same backport are fine; the run-time quirk detection keys on the driver's
# own version, not on this string.
MESA_VERSION="25.0.7-2~bpo12+1"

# Where apt's configuration lives (tests point this at a scratch folder).
APT_DIR="${CUBEFLECT_APT_DIR:-/etc/apt}"

# The archive this machine takes Debian 12 from, as "URI<TAB>Signed-By": the
# first enabled deb source of the suite "bookworm" with the component "main"
# (Debian's own, not a third party's), from deb822 *.sources stanzas, else
# from one-line sources.list entries. Empty when there is none.
bookworm_mirror() {
  local sources=() lists=() f
  for f in "$APT_DIR"/sources.list.d/*.sources; do [ -f "$f" ] && sources+=("$f"); done
  for f in "$APT_DIR"/sources.list "$APT_DIR"/sources.list.d/*.list; do [ -f "$f" ] && lists+=("$f"); done
  local found=""
  if [ ${#sources[@]} -gt 0 ]; then
    found="$(awk '
      function has(list, word) { return (" " list " ") ~ (" " word " ") }
      function flush() {
        if (!done && has(types, "deb") && has(suites, "bookworm") && has(comps, "main") && enabled != "no" && uris != "") {
          split(uris, u, " "); printf "%s\t%s\n", u[1], signed; done = 1
        }
        types = ""; suites = ""; comps = ""; uris = ""; signed = ""; enabled = ""
      }
      FNR == 1 { flush() }
      /^[ \t]*#/ { next }
      /^[ \t]*$/ { flush(); next }
      {
        key = tolower($1); sub(/:$/, "", key); $1 = ""; sub(/^ +/, "")
        if (key == "types") types = $0
        else if (key == "suites") suites = $0
        else if (key == "components") comps = $0
        else if (key == "uris") uris = $0
        else if (key == "signed-by") signed = $0
        else if (key == "enabled") enabled = tolower($0)
      }
      END { flush() }
    ' "${sources[@]}")"
  fi
  if [ -z "$found" ] && [ ${#lists[@]} -gt 0 ]; then
    found="$(awk '
      /^[ \t]*#/ { next }
      !done && $1 == "deb" {
        i = 2; signed = ""
        if ($i ~ /^\[/) {
          while (i <= NF) {
            opt = $i; gsub(/[\[\]]/, "", opt)
            if (opt ~ /^signed-by=/) { signed = opt; sub(/^signed-by=/, "", signed) }
            if ($i ~ /\]$/) break
            i++
          }
          i++
        }
        if (i + 1 > NF || $(i + 1) != "bookworm") next
        for (k = i + 2; k <= NF; k++) if ($k == "main") { printf "%s\t%s\n", $i, signed; done = 1; next }
      }
    ' "${lists[@]}")"
  fi
  printf '%s' "$found"
}

if [ "${1:-}" = "--print-mirror" ]; then
  mirror="$(bookworm_mirror)"
  if [ -z "$mirror" ]; then
    echo "setup: no Debian 12 (bookworm) apt source in $APT_DIR/sources.list or $APT_DIR/sources.list.d/" >&2
    exit 1
  fi
  printf '%s\n' "$mirror"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive

# bookworm-backports from the same archive as bookworm itself (a machine
# behind its own mirror or proxy keeps using it); nothing when it is there.
if ! grep -rqsE '^[^#]*bookworm-backports' "$APT_DIR"/sources.list "$APT_DIR"/sources.list.d/; then
  mirror="$(bookworm_mirror)"
  if [ -z "$mirror" ]; then
    echo "setup: no Debian 12 (bookworm) apt source in $APT_DIR/sources.list or $APT_DIR/sources.list.d/;" \
      "configure one (this is Debian 12?) and run this again" >&2
    exit 1
  fi
  uri="${mirror%%$'\t'*}"
  signed="${mirror#*$'\t'}"
  {
    echo "Types: deb"
    echo "URIs: $uri"
    echo "Suites: bookworm-backports"
    echo "Components: main"
    if [ -n "$signed" ]; then echo "Signed-By: $signed"; fi
  } | $SUDO tee "$APT_DIR/sources.list.d/cubeflect-backports.sources" >/dev/null
  echo "setup: added bookworm-backports from $uri"
fi

$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends \
  ca-certificates cmake python3 g++ make git pkg-config \
  libvulkan1 vulkan-validationlayers vulkan-tools \
  fonts-dejavu-core \
  xvfb xauth xdotool openbox libx11-6 libx11-xcb1 libxcursor1 libxi6 libxrandr2 libxkbcommon-x11-0
if ! $SUDO apt-get install -y -q --no-install-recommends -t bookworm-backports \
  "mesa-vulkan-drivers=${MESA_VERSION}"; then
  echo "setup: pinned mesa-vulkan-drivers ${MESA_VERSION} not available; taking bookworm-backports' current one" >&2
  $SUDO apt-get install -y -q --no-install-recommends -t bookworm-backports mesa-vulkan-drivers
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust 1.88 or later (https://rustup.rs) and run this again" >&2
  exit 1
fi
echo "setup: done"
