#!/usr/bin/env bash
# Reproduces models/dbc-compact.onnx from the data generator: two datasets of the
# generate example (mixed sizes), then training/train.py with the shipped settings.
#
#   bash training/reproduce.sh [DATA_DIR]      (default: target/dbc-data)
#
# On the 2-core CPU of our CI machine: about 4 minutes of generation, about 35 minutes of
# training. With a GPU or under torchrun the same command line of train.py works.
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-target/dbc-data}"
cargo build --release --example generate
./target/release/examples/generate --out "$data/dbc" --count 6000 --width 320 --height 180 --seed 2026
./target/release/examples/generate --out "$data/dbc43" --count 3000 --width 256 --height 192 --seed 2027
./target/release/examples/generate --out "$data/dbc-b" --count 6000 --width 320 --height 180 --seed 2030
./target/release/examples/generate --out "$data/dbc43-b" --count 3000 --width 256 --height 192 --seed 2031
python3 training/train.py --data "$data/dbc" "$data/dbc43" "$data/dbc-b" "$data/dbc43-b" \
    --out models/dbc-compact.onnx --epochs 20 --batch 64 --lr 2e-3 --seed 2026 --threads 2 \
    --targets corner --target-clip 4
