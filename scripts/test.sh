#!/usr/bin/env bash
# The whole test suite: install what is missing, then formatting, lints, the API docs and every test
# (all Vulkan tests run under VK_LAYER_KHRONOS_validation with synchronization validation).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# rustup puts cargo in ~/.cargo/bin, which a fresh shell may not have on PATH yet.
export PATH="$HOME/.cargo/bin:$PATH"
cargo fmt --all -- --check
if [ ! -d target/debug/build ] || ! ls target/debug/build | grep -q '^shaderc-sys'; then
  echo "test.sh: first build: compiling shaderc's C++ from source takes about 7 minutes on 2 cores (once), then the tests about 13" >&2
fi
cargo clippy --all-targets -- -D warnings
# The API docs build without a broken or private link.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet
cargo test
