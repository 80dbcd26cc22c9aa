#!/usr/bin/env bash
# Installs what lightwave needs on Debian 12 (as root), skipping what is already there:
# the Vulkan loader and lavapipe (Mesa's CPU Vulkan driver), the Khronos validation
# layers, vulkaninfo, Xvfb for the viewer tests, and the C++ toolchain that shaderc's
# build-from-source needs (cmake, ninja, python3, g++).
set -euo pipefail
pkgs=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools xvfb xauth
      cmake ninja-build python3 g++ pkg-config)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
if ! command -v cargo >/dev/null 2>&1; then
  if [ -x "$HOME/.cargo/bin/cargo" ]; then
    echo "setup: cargo is in ~/.cargo/bin; add it to PATH (source ~/.cargo/env)" >&2
  else
    echo "setup: no Rust toolchain; install one (e.g. apt-get install cargo, or rustup), then rerun" >&2
  fi
  exit 1
fi
