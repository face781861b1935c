#!/usr/bin/env bash
# Builds the C library in release and installs it with its headers and pkg-config file:
#   bash ffi/install.sh /usr/local
# then a C or C++ project links it with
#   cc app.c $(pkg-config --cflags --libs brown-conrady)
# (PKG_CONFIG_PATH=PREFIX/lib/pkgconfig if PREFIX is not a system prefix).
set -euo pipefail
prefix=${1:?usage: ffi/install.sh PREFIX}
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
cargo build --release -p brown-conrady-ffi
target=${CARGO_TARGET_DIR:-$repo/target}/release
version=$(sed -n 's/^version = "\(.*\)"/\1/p' ffi/Cargo.toml | head -n1)
install -d "$prefix/lib/pkgconfig" "$prefix/include"
install -m 644 "$target/libbrown_conrady_ffi.a" "$prefix/lib/"
install -m 755 "$target/libbrown_conrady_ffi.so" "$prefix/lib/"
install -m 644 include/brown_conrady.h include/brown_conrady.hpp "$prefix/include/"
sed -e "s|@LIBDIR@|$prefix/lib|" -e "s|@INCLUDEDIR@|$prefix/include|" -e "s|@VERSION@|$version|" \
    ffi/brown-conrady.pc.in >"$prefix/lib/pkgconfig/brown-conrady.pc"
echo "installed brown-conrady $version into $prefix"
