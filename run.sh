#!/usr/bin/env bash
# pbd's one entry point (README):
#   ./run.sh demo    install what is missing, build, run the demonstration
#   ./run.sh test    install what is missing, build, run the test suite
#   ./run.sh build   install what is missing, build (Release, ccache, -j2)
#   ./run.sh bench   build, then run the benchmarks
# PBD_BUILD_DIR (default build/) and PBD_SANITIZE=ON (ASan+UBSan) are honoured.
set -euo pipefail
cd "$(dirname "$0")"
what="${1:-}"
case "$what" in demo|test|build|bench) ;; *)
  echo "usage: ./run.sh demo|test|build|bench" >&2; exit 1 ;;
esac

deploy/setup.sh
build_dir="${PBD_BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DPBD_SANITIZE="${PBD_SANITIZE:-OFF}"
cmake --build "$build_dir" -j2

case "$what" in
  demo) deploy/demo.sh "$build_dir" ;;
  test) ctest --test-dir "$build_dir" --output-on-failure -j2 ;;
  bench)
    "$build_dir/tests/dds_round_trip_bench"
    "$build_dir/tests/hmm_bench"
    "$build_dir/tests/spotter_bench"
    "$build_dir/tests/planning_bench"
    "$build_dir/tests/stereo_render_bench"
    "$build_dir/tests/depth_bench"
    "$build_dir/tests/octomap_bench"
    "$build_dir/tests/cch_bench"
    "$build_dir/tests/template_matching_bench"
    "$build_dir/tests/model_store_bench"
    "$build_dir/tests/devices_playback_bench"
    "$build_dir/tests/attention_bench"
    "$build_dir/tests/gateway_wrk_bench"
    "$build_dir/tests/gateway_wrk_bench" --store postgresql
    "$build_dir/tests/e2e_bench" ;;
  build) ;;
esac
