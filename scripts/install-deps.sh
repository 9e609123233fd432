#!/usr/bin/env bash
# Installs the Debian 12 packages kinrepair needs, only those that are missing.
# Usage: scripts/install-deps.sh [--demo | --fuzz]
#   --demo   only what the library and the CLI need (the quick start: scripts/quickstart.sh)
#   (none)   also GoogleTest, Google Benchmark, Slurm and munge (tests/slurm), and the browser test's chromium,
#            node + npm and web/node_modules
#   --fuzz   all of that, and clang + libFuzzer for the fuzz targets and the sanitizer build (scripts/test.sh)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
set_name="${1:-tests}"
case "$set_name" in
  --demo | tests | --fuzz) ;;
  *) echo "usage: $0 [--demo | --fuzz]" >&2; exit 2 ;;
esac

# Installs those of the given Debian packages that are missing.
install_missing() {
  local missing=() p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  echo "installing: ${missing[*]}"
  local sudo_cmd=""
  [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# The library and the CLI.
install_missing cmake ninja-build g++ pkg-config libeigen3-dev libfmt-dev nlohmann-json3-dev libcli11-dev libtbb-dev libtinygltf-dev \
  libxxhash-dev
[[ "$set_name" == "--demo" ]] && exit 0

# The Python module (python/, built when these are there) and its pytest suite; mypy checks the type
# stubs (python/kinrepair.pyi) against code that uses them. Matplotlib only makes
# docs/images/python-trajectory.png (scripts/python_plot.py); the tests do not need it.
install_missing pybind11-dev python3-dev python3-numpy python3-pytest python3-mypy

# The tests and benchmarks.
test_packages=(libgtest-dev libgmock-dev libbenchmark-dev)
[[ "$set_name" == "--fuzz" ]] && test_packages+=(clang libclang-rt-14-dev)
install_missing "${test_packages[@]}"

# The Slurm test (tests/slurm, SlurmSlow): a one-node cluster the test starts itself (it skips without them).
install_missing slurm-wlm munge

# The HTML report's front end and its browser test (tests/browser): Debian's chromium, node + npm
# (Debian's, unless a node is already there), and web/node_modules from web/package-lock.json.
web_packages=(chromium)
command -v node >/dev/null || web_packages+=(nodejs)
command -v npm >/dev/null || web_packages+=(npm)
install_missing "${web_packages[@]}"
# npm ci only when node_modules is missing or older than the lock file.
if [[ ! -f "$root/web/node_modules/.package-lock.json" || "$root/web/package-lock.json" -nt "$root/web/node_modules/.package-lock.json" ]]; then
  echo "installing web/node_modules (npm ci)"
  (cd "$root/web" && npm ci --no-audit --no-fund --loglevel=error) ||
    echo "warning: npm ci in web/ failed: the report embeds the committed web/dist/report.js and the browser test skips" >&2
fi
