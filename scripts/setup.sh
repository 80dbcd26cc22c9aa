#!/usr/bin/env bash
# Installs what lightwave needs on Debian 12 (as root), skipping what is already there:
# the Vulkan loader and lavapipe (Mesa's CPU Vulkan driver), the Khronos validation
# layers, vulkaninfo, Xvfb and the X client libraries the viewer's window loads at run
# time (Xcursor, Xi, xkbcommon), /usr/bin/time for the viewer's memory soak, the C++
# toolchain and git that shaderc's build-from-source needs (cmake, ninja, python3, g++),
# and curl with the CA store for rustup and crates.io.
set -euo pipefail
pkgs=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools xvfb xauth
      libxcursor1 libxi6 libxkbcommon0 libxkbcommon-x11-0 time
      cmake ninja-build python3 g++ pkg-config git curl ca-certificates)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" != 0 ]; then
    echo "setup: missing ${missing[*]}: run this as root (or install them with apt-get), then rerun" >&2
    exit 1
  fi
  echo "setup: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  # A first boot's unattended upgrade may hold the lock for a while; an install that was
  # interrupted before must be finished first.
  dpkg --configure -a >&2
  apt-get -o DPkg::Lock::Timeout=300 update -qq
  apt-get -o DPkg::Lock::Timeout=300 install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
# Rust: Debian 12's own cargo (1.63) is too old for the dependencies, so the toolchain
# comes from rustup (stable, with rustfmt and clippy) when none is on PATH or in ~/.cargo.
if ! command -v cargo >/dev/null 2>&1 && [ ! -x "$HOME/.cargo/bin/cargo" ]; then
  echo "setup: no Rust toolchain; installing stable with rustup" >&2
  curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs \
    | sh -s -- -y --profile minimal --component rustfmt,clippy >&2 \
    || { echo "setup: rustup failed; install Rust (https://rustup.rs), then rerun" >&2; exit 1; }
fi
export PATH="$HOME/.cargo/bin:$PATH"
# A rustup install cut short has no default toolchain, and one made without them lacks
# rustfmt or clippy (test.sh runs both): complete it, touching nothing that works.
if command -v rustup >/dev/null 2>&1; then
  rustup show active-toolchain >/dev/null 2>&1 || { echo "setup: rustup has no default toolchain; installing stable" >&2; rustup default stable >&2; }
  cargo fmt --version >/dev/null 2>&1 || rustup component add rustfmt >&2
  cargo clippy --version >/dev/null 2>&1 || rustup component add clippy >&2
fi
# The minimum Rust is Cargo.toml's rust-version (tests/msrv.rs checks it against the lock).
need=$(sed -n 's/^rust-version = "\(.*\)"/\1/p' "$(dirname "$0")/../Cargo.toml")
have=$(cargo --version | awk '{print $2}')
if [ "$(printf '%s\n%s\n' "$need" "$have" | sort -V | head -1)" != "$need" ]; then
  if command -v rustup >/dev/null 2>&1; then
    echo "setup: cargo $have is older than $need; run 'rustup update stable', then rerun" >&2
  else
    echo "setup: cargo $have is older than $need (Debian's own is); install Rust with rustup (https://rustup.rs), then rerun" >&2
  fi
  exit 1
fi
