# libFuzzer targets (clang, Debian's libfuzzer-14-dev): configure a separate build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DELBOWCAL_FUZZ=ON
# (scripts/check does it), which instruments everything with -fsanitize=fuzzer-no-link,address,
# undefined. Each target runs on its seed corpus in fuzz/corpus/.
foreach(target fuzz_recording_csv fuzz_scenario)
  add_executable(${target} ${target}.cc)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_recording_csv PRIVATE elbowcal_common)
target_link_libraries(fuzz_scenario PRIVATE elbowcal_runner)
