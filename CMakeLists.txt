cmake_minimum_required(VERSION 3.25)
project(elbowcal VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ELBOWCAL_BUILD_TESTS "Build the unit tests and accuracy gates" ON)
option(ELBOWCAL_BUILD_BENCH "Build the benchmarks when Google Benchmark is found" ON)
option(ELBOWCAL_NATIVE "Compile for this machine's CPU (-march=native): faster, not portable" OFF)
option(ELBOWCAL_BUILD_PYTHON "Build the Python module (pybind11) into build/python" ON)
option(ELBOWCAL_WERROR "Treat compiler warnings as errors (scripts/setup turns it on)" OFF)
option(ELBOWCAL_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see fuzz/CMakeLists.txt)" OFF)
option(ELBOWCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (use Debug)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(mujoco REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(ELBOWCAL_WERROR)
  add_compile_options(-Werror)
endif()
# the static libraries go into the Python module (a shared object) too
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(ELBOWCAL_NATIVE)
  add_compile_options(-march=native)
endif()
if(ELBOWCAL_FUZZ)
  add_compile_options(-O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ELBOWCAL_SANITIZE)
  # -O1: the sanitized tests run in minutes rather than the better part of an hour at -O0
  add_compile_options(-O1 -fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# where the binaries find the shipped model, scenarios and plotting script
set(ELBOWCAL_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

if(ELBOWCAL_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(common)
add_subdirectory(fusion)
add_subdirectory(estimator)
add_subdirectory(frontend)
add_subdirectory(sim)
add_subdirectory(runner)
add_subdirectory(apps)

# installation: the libraries as a CMake package (find_package(elbowcal), targets elbowcal::...),
# their headers under include/elbowcal/, the CLI, and the data it finds at run time under
# share/elbowcal/ (common/paths.h)
include(CMakePackageConfigHelpers)
set(ELBOWCAL_LIBRARIES common fusion estimator frontend sim runner)
foreach(lib ${ELBOWCAL_LIBRARIES})
  set_target_properties(elbowcal_${lib} PROPERTIES EXPORT_NAME ${lib})
  install(TARGETS elbowcal_${lib} EXPORT elbowcalTargets ARCHIVE DESTINATION lib)
  install(DIRECTORY ${lib}/ DESTINATION include/elbowcal/${lib} FILES_MATCHING PATTERN "*.h"
    PATTERN "internal" EXCLUDE)
endforeach()
install(TARGETS elbowcal RUNTIME DESTINATION bin)
install(FILES models/arm.xml DESTINATION share/elbowcal/models)
install(FILES tools/plot.py DESTINATION share/elbowcal/tools)
install(DIRECTORY scenarios/ DESTINATION share/elbowcal/scenarios)
install(EXPORT elbowcalTargets NAMESPACE elbowcal:: DESTINATION lib/cmake/elbowcal)
configure_package_config_file(cmake/elbowcalConfig.cmake.in
  ${PROJECT_BINARY_DIR}/elbowcalConfig.cmake INSTALL_DESTINATION lib/cmake/elbowcal)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/elbowcalConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/elbowcalConfig.cmake
              ${PROJECT_BINARY_DIR}/elbowcalConfigVersion.cmake
        DESTINATION lib/cmake/elbowcal)

if(ELBOWCAL_BUILD_PYTHON)
  # Debian's python3 (it has numpy and pytest from apt); a python first on PATH (pyenv) may not
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "pybind11 or Python development files not found: the Python module is skipped")
  endif()
endif()

if(ELBOWCAL_FUZZ)
  add_subdirectory(fuzz)
endif()

if(ELBOWCAL_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ is skipped")
  endif()
endif()

if(ELBOWCAL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
