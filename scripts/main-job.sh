#!/usr/bin/env bash
# The main job: install what is missing, build, and render the built-in Cornell box with
# indirect light (validation on), then say where the PNG is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# rustup puts cargo in ~/.cargo/bin, which a fresh shell may not have on PATH yet.
export PATH="$HOME/.cargo/bin:$PATH"
mkdir -p out
cargo run --quiet -- render --scene cornell --mode indirect-no-shadows --validate --out out/cornell.png "$@"
echo "PNG: $(pwd)/out/cornell.png"
