#!/usr/bin/env bash
# Builds the C library in release and installs it with its headers, pkg-config files and
# CMake package:
#   bash ffi/install.sh /usr/local          # or any prefix; a relative one is made absolute
#   DESTDIR=/tmp/stage bash ffi/install.sh /usr   # staged, for packaging
# Then a C or C++ project links it with
#   cc app.c $(pkg-config --cflags --libs brown-conrady)            # shared
#   cc app.c $(pkg-config --cflags --libs brown-conrady-static)     # static archive
# or, in CMake, find_package(brown_conrady CONFIG REQUIRED) and
#   target_link_libraries(app PRIVATE brown_conrady::brown_conrady)   # or brown_conrady::static
# (PKG_CONFIG_PATH=PREFIX/lib/pkgconfig or CMAKE_PREFIX_PATH=PREFIX if PREFIX is not a
# system prefix, and the shared library needs PREFIX/lib on the run-time library path).
# BC_FEATURES=onnx builds the single-image estimator in (bc_estimator_*; the pkg-config
# files and the CMake targets then define BC_FEATURE_ONNX for the header).
# BC_LIB_DIR=DIR installs the libbrown_conrady_ffi.{a,so} found in DIR instead of building
# (built with BC_FEATURES).
set -euo pipefail
prefix=${1:?usage: ffi/install.sh PREFIX}
case "$prefix" in
    /*) ;;
    *) prefix="$(pwd)/$prefix" ;;
esac
prefix=$(realpath -m "$prefix")
stage=${DESTDIR:-}
repo=$(cd "$(dirname "$0")/.." && pwd)
if [ -n "${BC_LIB_DIR:-}" ]; then
    libs=$BC_LIB_DIR
else
    (cd "$repo" && cargo build --release -p brown-conrady-ffi --features "${BC_FEATURES:-}")
    libs=${CARGO_TARGET_DIR:-$repo/target}/release
fi
version=$(sed -n 's/^version = "\(.*\)"/\1/p' "$repo/ffi/Cargo.toml" | head -n1)
major=${version%%.*}
defines=""
case ",${BC_FEATURES:-}," in
    *,onnx,*) defines="BC_FEATURE_ONNX" ;;
esac
lib=$stage$prefix/lib
install -d "$lib/pkgconfig" "$lib/cmake/brown_conrady" "$stage$prefix/include"
install -m 644 "$libs/libbrown_conrady_ffi.a" "$lib/libbrown_conrady.a"
install -m 755 "$libs/libbrown_conrady_ffi.so" "$lib/libbrown_conrady.so.$version"
ln -sf "libbrown_conrady.so.$version" "$lib/libbrown_conrady.so.$major"
ln -sf "libbrown_conrady.so.$major" "$lib/libbrown_conrady.so"
# The names of earlier releases, for link lines that spell them out.
ln -sf libbrown_conrady.a "$lib/libbrown_conrady_ffi.a"
ln -sf "libbrown_conrady.so.$major" "$lib/libbrown_conrady_ffi.so"
install -m 644 "$repo/include/brown_conrady.h" "$repo/include/brown_conrady.hpp" \
    "$repo/include/brown_conrady_opencv.hpp" "$stage$prefix/include/"
fill() {
    sed -e "s|@PREFIX@|$prefix|g" -e "s|@VERSION@|$version|g" -e "s|@MAJOR@|$major|g" \
        -e "s|@CFLAGS@|${defines:+ -D$defines}|g" -e "s|@DEFINES@|$defines|g" "$1" >"$2"
}
fill "$repo/ffi/brown-conrady.pc.in" "$lib/pkgconfig/brown-conrady.pc"
fill "$repo/ffi/brown-conrady-static.pc.in" "$lib/pkgconfig/brown-conrady-static.pc"
fill "$repo/ffi/cmake/brown_conradyConfig.cmake.in" "$lib/cmake/brown_conrady/brown_conradyConfig.cmake"
fill "$repo/ffi/cmake/brown_conradyConfigVersion.cmake.in" \
    "$lib/cmake/brown_conrady/brown_conradyConfigVersion.cmake"
echo "installed brown-conrady $version into $stage$prefix"
