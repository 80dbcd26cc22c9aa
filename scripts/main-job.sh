#!/usr/bin/env bash
# The main job: install what is missing, build, and render the built-in Cornell box with
# indirect light (validation on), then say where the PNG is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# rustup puts cargo in ~/.cargo/bin, which a fresh shell may not have on PATH yet.
export PATH="$HOME/.cargo/bin:$PATH"
mkdir -p out
if [ ! -d target/debug/build ] || ! ls target/debug/build | grep -q '^shaderc-sys'; then
  echo "main-job: first build: compiling shaderc's C++ from source takes about 7 minutes on 2 cores (once)" >&2
fi
cargo run -- render --scene cornell --mode indirect-no-shadows --validate --out out/cornell.png "$@"
echo "PNG: $(pwd)/out/cornell.png"
