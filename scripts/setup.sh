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

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive

if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
  echo "deb http://deb.debian.org/debian bookworm-backports main" |
    $SUDO tee /etc/apt/sources.list.d/cubeflect-backports.list >/dev/null
fi

$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends \
  ca-certificates cmake python3 g++ make git pkg-config \
  libvulkan1 vulkan-validationlayers vulkan-tools \
  fonts-dejavu-core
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
