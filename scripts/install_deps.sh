#!/usr/bin/env bash
# Installs what semnav needs on Debian 12. Idempotent: does nothing when everything is present.
#   scripts/install_deps.sh          build + run dependencies
#   scripts/install_deps.sh --test   also the test dependencies (chromium, node packages)
set -euo pipefail
cd "$(dirname "$0")/.."

PKGS=(build-essential cmake ccache pkg-config
      libeigen3-dev libceres-dev libpcl-dev libopencv-dev libboost-dev nlohmann-json3-dev
      libsqlite3-dev sqlite3 libpq-dev libyaml-cpp-dev libicu-dev libgtest-dev libgmock-dev
      libbenchmark-dev
      librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev
      libroscpp-dev libnav-msgs-dev libvisualization-msgs-dev libtf2-msgs-dev
      ros-core python3-sensor-msgs python3-geometry-msgs python3-nav-msgs
      python3-tf2-msgs python3-visualization-msgs
      libtesseract-dev tesseract-ocr-eng)
if [[ "${1:-}" == "--test" ]]; then
  # postgresql: the storage and fleet tests start a throw-away PostgreSQL server of their own.
  PKGS+=(chromium nodejs npm curl jq postgresql)
fi

missing=()
for p in "${PKGS[@]}"; do
  # nodejs/npm may come from outside Debian's packages: accept the commands being present.
  if [[ "$p" == nodejs ]] && command -v node >/dev/null; then continue; fi
  if [[ "$p" == npm ]] && command -v npm >/dev/null; then continue; fi
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if (( ${#missing[@]} )); then
  echo "install_deps: installing ${missing[*]}"
  if [[ $(id -u) -ne 0 ]]; then
    SUDO=sudo
  else
    SUDO=
  fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [[ "${1:-}" == "--test" ]]; then
  # Node tooling pinned in package-lock.json: tests/browser (playwright-core), tests/contract
  # (Redocly CLI lint, Prism validating proxy). Reinstalled when a lock changes.
  for dir in tests/browser tests/contract; do
    [[ -f $dir/package-lock.json ]] || continue
    stamp=$dir/node_modules/.semnav-lock
    if [[ ! -f "$stamp" ]] || ! cmp -s $dir/package-lock.json "$stamp"; then
      (cd $dir && npm ci --no-audit --no-fund --loglevel=error)
      cp $dir/package-lock.json "$stamp"
    fi
  done
fi
echo "install_deps: ok"
