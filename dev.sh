#!/usr/bin/env bash
# facework's one entry point for a fresh Debian 12 machine:
#   ./dev.sh demo    install what is missing, build (Release), generate the sample
#                    session and run every pipeline step on it
#   ./dev.sh test    install what is missing, build, run every test through CTest
#   ./dev.sh bench   build and run the benchmark programs of bench/
#   ./dev.sh build   install what is missing and build
#   ./dev.sh fuzz [S] build the libFuzzer targets with clang (build-fuzz/) and run
#                    each file reader's for S seconds (default 60); not part of test
# Environment: BUILD_DIR (default build), JOBS (default: all cores), CI=true
# turns warnings into errors.
set -euo pipefail
cd "$(dirname "$0")"
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}

build() {
  scripts/setup.sh
  local werror=OFF
  [[ "${CI:-}" == "true" ]] && werror=ON
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFACEWORK_WERROR=$werror >/dev/null
  cmake --build "$BUILD_DIR" -j "$JOBS"
}

case "${1:-}" in
  build) build ;;
  test)
    build
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS"
    ;;
  demo)
    build
    scripts/demo.sh "$BUILD_DIR"
    ;;
  bench)
    build
    for b in "$BUILD_DIR"/bench/bench_*; do "$b"; done
    ;;
  fuzz)
    fuzz/run.sh "${@:2}"
    ;;
  *)
    echo "usage: ./dev.sh demo|test|bench|build|fuzz [seconds]" >&2
    exit 1
    ;;
esac
