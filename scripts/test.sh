#!/usr/bin/env bash
# The whole test suite: install what is missing, then formatting, lints, the API docs and every test
# (all Vulkan tests run under VK_LAYER_KHRONOS_validation with synchronization validation).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# rustup puts cargo in ~/.cargo/bin, which a fresh shell may not have on PATH yet.
export PATH="$HOME/.cargo/bin:$PATH"
cargo fmt --all -- --check
cargo clippy --all-targets --quiet -- -D warnings
# The API docs build without a broken or private link.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet
cargo test
