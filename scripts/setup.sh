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
# Rust: Debian 12's own cargo (1.63) is too old for the dependencies, so the toolchain
# comes from rustup (stable, with rustfmt and clippy) when none is on PATH or in ~/.cargo.
if ! command -v cargo >/dev/null 2>&1 && [ ! -x "$HOME/.cargo/bin/cargo" ]; then
  echo "setup: no Rust toolchain; installing stable with rustup" >&2
  command -v curl >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq --no-install-recommends curl ca-certificates >&2; }
  curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs \
    | sh -s -- -y --profile minimal --component rustfmt,clippy >&2 \
    || { echo "setup: rustup failed; install Rust (https://rustup.rs), then rerun" >&2; exit 1; }
fi
export PATH="$HOME/.cargo/bin:$PATH"
# The minimum Rust is Cargo.toml's rust-version (tests/msrv.rs checks it against the lock).
need=$(sed -n 's/^rust-version = "\(.*\)"/\1/p' "$(dirname "$0")/../Cargo.toml")
have=$(cargo --version | awk '{print $2}')
if [ "$(printf '%s\n%s\n' "$need" "$have" | sort -V | head -1)" != "$need" ]; then
  echo "setup: cargo $have is older than $need (Debian's own is); install Rust with rustup (https://rustup.rs), then rerun" >&2
  exit 1
fi
