#!/usr/bin/env bash
# Builds the libFuzzer targets with clang in build-fuzz/ and runs each for a
# bounded time (default 60 s each), starting from the seed inputs in
# fuzz/corpus/<target>/, tests/data/segmentation/ and ../shared/data/c3d/. Found crashes are saved
# as build-fuzz/artifacts/<target>/crash-*; the run exits non-zero if any
# target failed. Not part of ./dev.sh test.
# Usage: fuzz/run.sh [seconds_per_target] [target ...]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
shift || true
TARGETS=("$@")
if ((${#TARGETS[@]} == 0)); then
  TARGETS=(textgrid htk_label mlf eaf tiers_csv tiers_json trajectory c3d trc detections hand_labels htk_mmf
    htk_parameters hmm_binary trees)
fi
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
command -v clang++ >/dev/null || { echo "fuzz: clang++ not found: apt-get install clang (libFuzzer comes with it)" >&2; exit 1; }
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DFACEWORK_FUZZ=ON -DFACEWORK_BUILD_TESTS=OFF -DFACEWORK_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j "${JOBS:-2}" --target "${TARGETS[@]/#/fuzz_}"
failed=0
for t in "${TARGETS[@]}"; do
  work="$BUILD/corpus/$t"
  artifacts="$BUILD/artifacts/$t"
  mkdir -p "$work" "$artifacts"
  seeds=("fuzz/corpus/$t")
  case "$t" in
    textgrid) seeds+=(tests/data/segmentation) ;;
    # The real captures of ../shared/data/c3d, when the checkout sits beside it.
    c3d) for d in ../shared/data/c3d ../shared/data/c3d/sample01 ../shared/data/c3d/sample02; do
           [[ -d "$d" ]] && seeds+=("$d")
         done ;;
  esac
  echo "fuzz: $t for ${SECONDS_PER_TARGET}s" >&2
  if ! "$BUILD/fuzz/fuzz_$t" "$work" "${seeds[@]}" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 \
      -rss_limit_mb=2048 -max_len=65536 -artifact_prefix="$artifacts/" -print_final_stats=1 2>"$BUILD/fuzz_$t.log"; then
    echo "fuzz: $t FAILED, see $BUILD/fuzz_$t.log and $artifacts/" >&2
    failed=1
  fi
  grep -E "^stat::number_of_executed_units|^#[0-9]+.*DONE" "$BUILD/fuzz_$t.log" | tail -2 >&2 || true
done
exit $failed
