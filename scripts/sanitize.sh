#!/usr/bin/env bash
# Builds Glint with sanitizers into separate build folders and runs the tests they are for:
#   asan: -DGLINT_SANITIZE=address,undefined in build-asan/: the parsers' tests (JSON, PLY/OBJ,
#         .lp, photos, the API bodies, the daemon's bad-input test over HTTP) and the fuzz
#         targets over their seed corpora and kept crashers;
#   tsan: -DGLINT_SANITIZE=thread in build-tsan/: the daemon's, the live fit's and the
#         cameras' tests (worker pools, HTTP threads, the camera thread).
# Any finding fails the test that hit it. Usage: scripts/sanitize.sh [asan|tsan|all] (default all).
# GLINT_SANITIZE_JOBS: build and test parallelism (default: nproc).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
which="${1:-all}"
jobs="${GLINT_SANITIZE_JOBS:-$(nproc)}"
case "$which" in asan | tsan | all) ;; *) echo "usage: $0 [asan|tsan|all]" >&2; exit 2 ;; esac

# The tests of each kind, by executable (every test carries its executable's name as a label).
asan_tests=(strict_json_test camera_json_test lights_json_test scene_json_test model_json_test rti_manifest_test
  color_correction_json_test align_json_test api_json_test demo_scene_test mesh_io_test lp_file_test photo_test
  error_test glintd_options_test glintd_server_bad_input_test
  fuzz_mesh_ply fuzz_mesh_obj fuzz_lp_file fuzz_lights_json fuzz_camera_json fuzz_scene_json fuzz_color_json
  fuzz_api_json fuzz_photo_decode)
tsan_tests=(live_fit_test sim_camera_test camera_device_test frame_convert_test aravis_camera_test
  glintd_events_test glintd_store_test glintd_session_test glintd_capture_service_test glintd_server_test
  glintd_server_bad_input_test glintd_server_sphere_test glintd_auth_test glintd_metrics_test)

launcher=()
if command -v ccache > /dev/null; then
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}"
  export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

# run KIND SANITIZERS TESTS...
run() {
  local kind="$1" sanitizers="$2"
  shift 2
  local build="$root/build-$kind" start=$SECONDS
  echo "sanitize: $kind ($sanitizers) in $build: building ${#} test programs"
  # Ninja builds the listed targets as one graph (make would build them one after another).
  local generator=()
  [ ! -f "$build/CMakeCache.txt" ] && command -v ninja > /dev/null && generator=(-G Ninja)
  cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGLINT_SANITIZE="$sanitizers" \
    "${launcher[@]}" \
    > /dev/null
  cmake --build "$build" -j"$jobs" --target "$@"
  local built=$SECONDS
  local labels
  labels="^($(IFS='|'; echo "$*"))\$"
  (cd "$build" && ctest --output-on-failure -j"$jobs" --timeout 900 -L "$labels")
  echo "sanitize: $kind: built in $((built - start)) s, tests ran in $((SECONDS - built)) s"
}

suppressions="$root/scripts/sanitize"
# Leaks are findings too; the suppressions name only third-party libraries.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$suppressions/lsan.supp:print_suppressions=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:suppressions=$suppressions/tsan.supp}"

if [ "$which" = asan ] || [ "$which" = all ]; then run asan address,undefined "${asan_tests[@]}"; fi
if [ "$which" = tsan ] || [ "$which" = all ]; then run tsan thread "${tsan_tests[@]}"; fi
echo "sanitize: no findings"
