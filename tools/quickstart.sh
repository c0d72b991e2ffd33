#!/usr/bin/env bash
# Quick start: installs what is missing, builds, and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
tools/build.sh
build/bin/packetgrid demo --out out/demo
echo "outputs: out/demo (comparison.md, paper-agc/ and paper-mpc/ with their figures)"
