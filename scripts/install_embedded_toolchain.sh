#!/usr/bin/env bash
# Install the system packages the embedded tests need (Debian/Ubuntu, as root): the Arm GNU
# cross compiler with newlib (target builds, PIL firmware) and QEMU (the full-system
# cross-check). Without them those tests skip with this hint. The Python side (unicorn,
# capstone) is the 'embedded' extra, part of 'test'.
set -euo pipefail
need=()
command -v arm-none-eabi-gcc >/dev/null || need+=(gcc-arm-none-eabi libnewlib-arm-none-eabi)
[ -e /usr/lib/arm-none-eabi/newlib/libc.a ] || [ -e /usr/lib/arm-none-eabi/lib/libc.a ] \
    || need+=(libnewlib-arm-none-eabi)
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
if [ ${#need[@]} -eq 0 ]; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null; then
    echo "embedded tests will skip: install ${need[*]} (apt-get install ${need[*]})" >&2
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
