#!/usr/bin/env bash
# Installs the Debian 12 packages kinrepair needs, only those that are missing.
# Usage: scripts/install-deps.sh [--fuzz]   (--fuzz adds clang + libFuzzer for the fuzz targets)
set -euo pipefail

packages=(cmake ninja-build g++ pkg-config libeigen3-dev libfmt-dev nlohmann-json3-dev libcli11-dev
          libgtest-dev libgmock-dev libbenchmark-dev libtbb-dev)
if [[ "${1:-}" == "--fuzz" ]]; then
  packages+=(clang libclang-rt-14-dev)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  sudo_cmd=""
  [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The HTML report's front end and its browser test (tests/browser): Debian's chromium, node + npm
# (Debian's, unless a node is already there), and web/node_modules from web/package-lock.json.
root=$(cd "$(dirname "$0")/.." && pwd)
web_packages=(chromium)
command -v node >/dev/null || web_packages+=(nodejs)
command -v npm >/dev/null || web_packages+=(npm)
web_missing=()
for p in "${web_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || web_missing+=("$p")
done
if ((${#web_missing[@]})); then
  echo "installing: ${web_missing[*]}"
  sudo_cmd=""
  [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${web_missing[@]}" >/dev/null
fi
# npm ci only when node_modules is missing or older than the lock file.
if [[ ! -f "$root/web/node_modules/.package-lock.json" || "$root/web/package-lock.json" -nt "$root/web/node_modules/.package-lock.json" ]]; then
  echo "installing web/node_modules (npm ci)"
  (cd "$root/web" && npm ci --no-audit --no-fund --loglevel=error) ||
    echo "warning: npm ci in web/ failed: the report embeds the committed web/dist/report.js and the browser test skips" >&2
fi
