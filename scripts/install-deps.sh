#!/bin/sh
# Installs the Debian 12 packages that sdfkit's build, tests, demo and benchmarks use.
# Idempotent: only missing packages are installed. Uses sudo when not root.
#   install-deps.sh        what `make build`, `make test`, `make demo` and `make sanitize` use
#   install-deps.sh fuzz   also clang-14 and its libFuzzer/sanitizer runtimes, for `make fuzz`
#                          (llvm-14 brings llvm-symbolizer, for readable sanitizer stacks)
set -eu
EXTRA=""
if [ "${1:-}" = fuzz ]; then EXTRA="clang-14 libclang-rt-14-dev llvm-14"; fi
PKGS="$EXTRA build-essential cmake ninja-build ccache pkg-config
libopenvdb-dev libopenvdb-tools libboost-iostreams-dev libopenmesh-dev libcgal-dev libcgal-demo
libtinygltf-dev libmeshoptimizer-dev libglm-dev libtbb-dev libcli11-dev nlohmann-json3-dev libstb-dev libfmt-dev
libgtest-dev libgmock-dev libbenchmark-dev libgmp-dev libmpfr-dev libeigen3-dev
chromium zsh time jq man-db python3 python3-dev python3-numpy python3-pytest pybind11-dev python3-pip python3-setuptools python3-wheel python3-meshio
libopenmpi-dev openmpi-bin"
missing=""
for p in $PKGS; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $p"
  fi
done
# Node.js runs the Khronos glTF-Validator; some machines carry their own node and npm,
# whose packages conflict with Debian's npm, so Debian's are only installed when absent.
if ! command -v node >/dev/null 2>&1; then missing="$missing nodejs"; fi
if ! command -v npm >/dev/null 2>&1; then missing="$missing npm"; fi
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
if [ -n "$missing" ]; then
  echo "install-deps: installing:$missing"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq || true
  # shellcheck disable=SC2086
  $SUDO apt-get install -y -qq --no-install-recommends $missing
else
  echo "install-deps: all Debian packages present"
fi
# npm packages, into the project-local .tools/ (never global): the Khronos glTF-Validator and
# three.js (the tests load compact glTF with GLTFLoader + MeshoptDecoder; the build bundles it with
# esbuild into `sdfkit view`'s HTML), puppeteer-core (drives Debian's chromium in the preview test).
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
NPM_PKGS="gltf-validator three esbuild puppeteer-core"
npm_missing=""
for p in $NPM_PKGS; do
  if [ ! -f "$ROOT/.tools/node_modules/$p/package.json" ]; then npm_missing="$npm_missing $p"; fi
done
if [ -n "$npm_missing" ]; then
  echo "install-deps: installing (npm) into .tools/:$npm_missing"
  mkdir -p "$ROOT/.tools"
  # shellcheck disable=SC2086
  (cd "$ROOT/.tools" && npm install --silent --no-audit --no-fund $npm_missing >/dev/null 2>&1) \
    || echo "install-deps: warning: npm install$npm_missing failed; the glTF and preview tests will fail"
fi
