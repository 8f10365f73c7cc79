# The Python module: <build>/python/elbowcal/ (the package's .py files and the C++ extension),
# importable with PYTHONPATH=<build>/python.
pybind11_add_module(_elbowcal MODULE NO_EXTRAS module.cc)
target_link_libraries(_elbowcal PRIVATE elbowcal_runner)
set(ELBOWCAL_PY_DIR ${PROJECT_BINARY_DIR}/python/elbowcal)
set_target_properties(_elbowcal PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ELBOWCAL_PY_DIR})
# the package's Python half, copied on every build (so that edits reach the build tree)
add_custom_target(elbowcal_python_files ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ELBOWCAL_PY_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/elbowcal/__init__.py
          ${ELBOWCAL_PY_DIR}/__init__.py)
add_dependencies(_elbowcal elbowcal_python_files)

if(ELBOWCAL_BUILD_TESTS)
  find_program(ELBOWCAL_PYTEST NAMES pytest-3 pytest)
  if(ELBOWCAL_PYTEST)
    add_test(NAME python_test
             COMMAND ${Python_EXECUTABLE} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/tests
                     -p no:cacheprovider)
    set_tests_properties(python_test PROPERTIES
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;ELBOWCAL_BIN=$<TARGET_FILE:elbowcal>;ELBOWCAL_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      LABELS python TIMEOUT 300)
    add_test(NAME python_example
             COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/calibrate_simulated.py)
    set_tests_properties(python_example PROPERTIES
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python" LABELS python
      PASS_REGULAR_EXPRESSION "9d: j1 error")
  else()
    message(STATUS "pytest not found: the Python tests are skipped")
  endif()
endif()
