#!/usr/bin/env bash
# Quick start: installs what is missing, builds, and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
tools/build.sh
build/bin/packetgrid run scenarios/paper-agc.toml --out out/paper-agc
echo "outputs: out/paper-agc (timeseries.csv, summary.json, paper_panels.png)"
