#!/usr/bin/env bash
# Quick start: installs what is missing, builds, and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
tools/build.sh
build/bin/packetgrid run scenarios/fleet-tracking.toml --out out/fleet-tracking
echo "outputs: out/fleet-tracking (timeseries.csv, summary.json, vpp_pem_tracking.png)"
