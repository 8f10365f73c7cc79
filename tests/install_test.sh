#!/usr/bin/env bash
# elbowcal as a library others use: install the build into a prefix, build a small program
# against it with find_package(elbowcal), run it; the installed CLI finds its data under
# share/elbowcal (not in the source tree it was built from).
set -u
build=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail=0
check() { local name=$1; shift; if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi; }

cmake --install "$build" --prefix "$dir/prefix" > "$dir/install.log" 2>&1
check "cmake --install" test $? -eq 0
check "headers under include/elbowcal/" test -f "$dir/prefix/include/elbowcal/estimator/pipeline.h"
check "the package config" test -f "$dir/prefix/lib/cmake/elbowcal/elbowcalConfig.cmake"

mkdir -p "$dir/consumer"
cat > "$dir/consumer/CMakeLists.txt" <<'CM'
cmake_minimum_required(VERSION 3.25)
project(consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(elbowcal REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE elbowcal::estimator elbowcal::sim)
CM
cat > "$dir/consumer/main.cc" <<'CC'
#include <elbowcal/common/rotation.h>
#include <elbowcal/estimator/pipeline.h>
#include <elbowcal/sim/simulator.h>
#include <cstdio>
int main() {
  const elbowcal::Simulation sim = elbowcal::Simulate(elbowcal::DefaultScenario());
  const elbowcal::PipelineResult r = elbowcal::RunPipeline(sim.recording);
  const double err = elbowcal::AngleBetweenAxes(r.calibration.j1_S1, sim.truth.j1_S1, true);
  std::printf("identifiable %d, j1 error %.3f deg\n", r.calibration.identifiable, err * 57.29578);
  return r.calibration.usable() && err < 0.05 ? 0 : 1;
}
CC
cmake -S "$dir/consumer" -B "$dir/consumer/build" -DCMAKE_PREFIX_PATH="$dir/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$dir/consumer.log" 2>&1 &&
  cmake --build "$dir/consumer/build" >> "$dir/consumer.log" 2>&1
st=$?
[ $st -eq 0 ] || tail -20 "$dir/consumer.log"
check "a program builds against find_package(elbowcal)" test $st -eq 0
# run from elsewhere: the model is found from the installed share/ (ELBOWCAL_DATA_DIR unset)
(cd / && env -u ELBOWCAL_DATA_DIR -u ELBOWCAL_MODEL "$dir/consumer/build/consumer") > "$dir/run.out"
check "it calibrates a simulated trial" test $? -eq 0
# the installed CLI reads the installed model: break that one and it says so, naming it
echo "<mujoco><broken" > "$dir/prefix/share/elbowcal/models/arm.xml"
(cd / && env -u ELBOWCAL_DATA_DIR -u ELBOWCAL_MODEL "$dir/prefix/bin/elbowcal" simulate \
   --out "$dir/x.csv" --truth "$dir/x.json") 2> "$dir/err.txt" > /dev/null
check "the installed CLI uses share/elbowcal/models/arm.xml" grep -q "share/elbowcal/models/arm.xml" "$dir/err.txt"
[ $fail -eq 0 ] && echo "install_test: all passed"
exit $fail
