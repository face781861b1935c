#!/usr/bin/env bash
# Builds the test firmware for a Cortex-M4F (thumbv7em-none-eabihf), runs it under QEMU's
# mps2-an386 board with semihosting, and requires its output to equal the same checks run
# on the host, bit for bit. Then reports .text at opt-level "s" for the points alone and
# with meshes and remap, holds them to the size budgets, and fails when the f32 paths pull
# in any soft-float f64 routine (__aeabi_d*, or a conversion to f64): the Cortex-M4F's FPU
# is single precision, so f64 there is software, slow and large.
# Needs: rustup target add thumbv7em-none-eabihf; qemu-system-arm; binutils-arm-none-eabi.
set -euo pipefail
cd "$(dirname "$0")"
root=$(cd ../.. && pwd)
device=thumbv7em-none-eabihf
# Budgets in bytes of .text: all checks, and points only.
budget_all=32768
budget_points=16384

cargo build --quiet --release --target "$device" --target-dir "$root/target/firmware"
cargo build --quiet --release --target "$device" --no-default-features \
    --target-dir "$root/target/firmware-points"
cargo build --quiet --release --target-dir "$root/target/firmware-host"
elf=$root/target/firmware/$device/release/brown-conrady-firmware-check
points_elf=$root/target/firmware-points/$device/release/brown-conrady-firmware-check

on_device=$(timeout 120 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -nographic \
    -semihosting-config enable=on,target=native -kernel "$elf")
on_host=$("$root/target/firmware-host/release/brown-conrady-firmware-check")
echo "$on_device"
if [ "$on_device" != "$on_host" ]; then
    echo "the device and the host disagree; on the host:" >&2
    echo "$on_host" >&2
    exit 1
fi

text() { arm-none-eabi-size -A "$1" | awk '$1 == ".text" { print $2 }'; }
all=$(text "$elf")
points=$(text "$points_elf")
echo "firmware .text (opt-level s): points only $points B (budget $budget_points), points + meshes + remap $all B (budget $budget_all)"
soft_f64=$(arm-none-eabi-nm "$elf" "$points_elf" |
    awk '$3 ~ /^__aeabi_(d|[fiul]2d|l2d|ul2d)/ { print $3 }' | sort -u | tr '\n' ' ')
echo "soft-float f64 routines linked: ${soft_f64:-none}"
if [ -n "$soft_f64" ]; then
    echo "the f32 paths use f64 arithmetic (software on this FPU)" >&2
    exit 1
fi
if [ "$points" -gt "$budget_points" ] || [ "$all" -gt "$budget_all" ]; then
    echo "over the size budget" >&2
    exit 1
fi
echo "firmware checks passed on the device, identical to the host"
