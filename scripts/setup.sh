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
)
# Benchmark peers: installed when asked (UNTANGLE_WITH_PEERS=1), used only by bench/.
if [[ "${UNTANGLE_WITH_PEERS:-0}" == 1 ]]; then
  packages+=(libfcl-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[[ ${#missing[@]} -eq 0 ]] && exit 0

sudo=""
[[ $(id -u) -ne 0 ]] && sudo="sudo"
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
