#!/usr/bin/env bash
# Installs the Debian packages untangle builds with (DESIGN.md "Real parts").
# Idempotent: runs `apt-get update` and `apt-get install` only when a package is missing,
# and prints nothing when everything is already there.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libembree-dev libopenmesh-dev libtinygltf-dev libglm-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libstb-dev libcli11-dev
  libtbb-dev
  python3-numpy  # tests: ../shared/tools/motion_quality.py cross-checks core/motion_quality.h
)
# For the test suite only (`setup.sh --tests`, as `make test` runs it): the Blender add-on's test.
if [[ "${1:-}" == --tests ]]; then
  packages+=(blender)  # blender/ headless; its glTF exporter needs python3-numpy
fi
# Benchmark peers: installed when asked (UNTANGLE_WITH_PEERS=1), used only by bench/.
if [[ "${UNTANGLE_WITH_PEERS:-0}" == 1 ]]; then
  packages+=(libfcl-dev libompl-dev)
fi

# The Khronos glTF-Validator for the tests, from the npm registry, when Node.js is there.
install_validator() {
  local here
  here="$(cd "$(dirname "$0")/.." && pwd)"
  if command -v npm >/dev/null 2>&1 && [[ ! -d "$here/.tools/node_modules/gltf-validator" ]]; then
    echo "setup: installing gltf-validator (npm) into .tools/"
    npm install --silent --no-audit --no-fund --prefix "$here/.tools" gltf-validator@2.0.0-dev.3.10 >/dev/null 2>&1 ||
      echo "setup: gltf-validator not installed; the validator tests will skip"
  fi
}

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
  install_validator
  exit 0
fi

sudo=""
[[ $(id -u) -ne 0 ]] && sudo="sudo"
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
install_validator
