#!/usr/bin/env bash
# Builds the release library and benches/c/maps_vs_opencv.cpp against Debian's OpenCV
# (libopencv-core-dev, libopencv-imgproc-dev, libopencv-calib3d-dev) and runs it.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --quiet --release -p brown-conrady-ffi
out=target/bench-c
mkdir -p "$out"
c++ -std=c++17 -O2 -Iinclude -I/usr/include/opencv4 benches/c/maps_vs_opencv.cpp \
    target/release/libbrown_conrady_ffi.a -lopencv_calib3d -lopencv_imgproc -lopencv_core \
    -lpthread -ldl -lm -o "$out/maps_vs_opencv"
"$out/maps_vs_opencv"
