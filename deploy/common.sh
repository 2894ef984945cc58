# Shared by the deploy scripts: install what is missing from Debian 12, then configure and build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${RFDI_BUILD_DIR:-$ROOT/build}"

PACKAGES=(cmake ninja-build g++ pkg-config libeigen3-dev libprotobuf-dev protobuf-compiler
          libspdlog-dev libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
          gnuplot-nox libtinyxml2-dev libfastrtps-dev fastddsgen fastdds-tools clang libfuzzer-14-dev
          cyclonedds-dev cyclonedds-tools tshark openssl iproute2 libcpp-httplib-dev chromium)

install_packages() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "installing: ${missing[*]}"
    local sudo=""
    [[ $(id -u) -ne 0 ]] && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

# build [TARGET...]: configures and builds $BUILD; with RFDI_SANITIZE=ON (test.sh --sanitize) under
# AddressSanitizer and UndefinedBehaviorSanitizer, otherwise plain (also a directory configured
# sanitized before).
build() {
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=ON \
    -DRFDI_SANITIZE="${RFDI_SANITIZE:-OFF}" >/dev/null
  if (($#)); then cmake --build "$BUILD" -j "$(nproc)" --target "$@"; else cmake --build "$BUILD" -j "$(nproc)"; fi
}
