#!/usr/bin/env bash
# Installs the Debian 12 packages packetgrid builds and runs with (as root, or with sudo).
set -euo pipefail
PACKAGES=(build-essential cmake ninja-build pkg-config clang-format universal-ctags
          libeigen3-dev libboost-dev nlohmann-json3-dev libtomlplusplus-dev libcli11-dev
          libspdlog-dev libfmt-dev libgtest-dev libgmock-dev libbenchmark-dev
          coinor-libipopt-dev gnuplot-nox libssl-dev openssl libsqlite3-dev
          clang-14 libclang-rt-14-dev nats-server libnats-dev libmosquitto-dev
          libsuitesparse-dev chromium
          python3-dev python3-numpy pybind11-dev python3-pytest python3-matplotlib)
missing=()
for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    SUDO=""
    [[ $(id -u) -ne 0 ]] && SUDO="sudo"
    echo "installing: ${missing[*]}"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
# The dashboard's npm packages (web/package.json, its lock file pinning each version and hash):
# Node and npm from Debian unless the machine already has them (NodeSource's nodejs carries its
# own npm and conflicts with Debian's).
if ! command -v npm >/dev/null; then
    SUDO=""
    [[ $(id -u) -ne 0 ]] && SUDO="sudo"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends nodejs npm
fi
(cd "$(dirname "$0")/../web" && npm ci --no-audit --no-fund --loglevel=error)
