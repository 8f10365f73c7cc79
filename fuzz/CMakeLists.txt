# libFuzzer targets (clang, Debian's libfuzzer-14-dev): configure a separate build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DELBOWCAL_FUZZ=ON
# (scripts/check does it), which instruments everything with -fsanitize=fuzzer-no-link,address,
# undefined. Each target runs on its seed corpus in fuzz/corpus/ (fuzz_formats: the readers of
# other tools' files; fuzz_online: the online calibrator's Push).
foreach(target fuzz_recording_csv fuzz_scenario fuzz_formats fuzz_online)
  add_executable(${target} ${target}.cc)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_recording_csv PRIVATE elbowcal_common)
target_link_libraries(fuzz_scenario PRIVATE elbowcal_runner)
target_link_libraries(fuzz_formats PRIVATE elbowcal_common)
target_link_libraries(fuzz_online PRIVATE elbowcal_estimator)
