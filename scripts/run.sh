#!/usr/bin/env bash
# Installs what is needed, builds, and runs the product on the simulated device.
# Until the daemon lands this plans the paper's training preset and prints its metrics.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
scripts/build.sh
echo "== paper preset: inverse kinematics at the plantarflexion peak"
build/bin/ankle-plan ik --pose-deg 25.783,0,0
echo "== paper preset: plan metrics"
build/bin/ankle-plan metrics --preset paper
