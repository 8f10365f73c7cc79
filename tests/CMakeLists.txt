include(GoogleTest)

# elbowcal_test(NAME LIBS...): tests/NAME.cc as a gtest executable registered with CTest
function(elbowcal_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ELBOWCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             ELBOWCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

elbowcal_test(rotation_test elbowcal_common)
elbowcal_test(recording_test elbowcal_common)
elbowcal_test(text_fields_test elbowcal_common)
elbowcal_test(column_groups_test elbowcal_common)
elbowcal_test(yaml_config_test elbowcal_common)
elbowcal_test(paths_test elbowcal_common)
elbowcal_test(refusal_test elbowcal_estimator)
elbowcal_test(metrics_test elbowcal_runner)
elbowcal_test(trial_test elbowcal_runner)
elbowcal_test(results_io_test elbowcal_runner)
elbowcal_test(option_text_test elbowcal_runner)
elbowcal_test(refusal_messages_test elbowcal_runner)
elbowcal_test(scenario_test elbowcal_runner)
elbowcal_test(simulator_test elbowcal_sim)
elbowcal_test(motion_test elbowcal_sim)
elbowcal_test(joint_constraint_test elbowcal_runner Ceres::ceres)
elbowcal_test(calibration_test elbowcal_runner)
elbowcal_test(ceres_solver_test elbowcal_runner)
elbowcal_test(heading_choice_test elbowcal_estimator)
elbowcal_test(kernels_test elbowcal_estimator)
elbowcal_test(heading_rts_test elbowcal_estimator)
elbowcal_test(heading_path_test elbowcal_sim)
elbowcal_test(options_test elbowcal_estimator)
elbowcal_test(joint_angles_test elbowcal_runner)
elbowcal_test(heading_tracker_test elbowcal_runner)
elbowcal_test(sweep_test elbowcal_runner)
elbowcal_test(gates_test elbowcal_runner)
elbowcal_test(flexible_heading_test elbowcal_runner)
elbowcal_test(verdict_test elbowcal_runner)
elbowcal_test(axis_refinement_test elbowcal_estimator)
elbowcal_test(screening_test elbowcal_runner)
elbowcal_test(online_test elbowcal_runner)
elbowcal_test(orientation_filter_test elbowcal_sim elbowcal_fusion)
elbowcal_test(recording_fusion_test elbowcal_sim elbowcal_fusion)
elbowcal_test(magnetic_test elbowcal_sim)
elbowcal_test(formats_test elbowcal_runner)
elbowcal_test(gyro_lowpass_test elbowcal_runner)
elbowcal_test(hinge_test elbowcal_runner)
elbowcal_test(pipeline_hinge_test elbowcal_runner)
elbowcal_test(heading_smoother_test elbowcal_runner)
elbowcal_test(pipeline_test elbowcal_runner)

add_test(NAME cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:elbowcal>)
add_test(NAME accuracy_gates COMMAND elbowcal gate ${PROJECT_SOURCE_DIR}/scenarios/gates.yaml)

# the real recordings of ../shared/realdata (tools/realdata.py --check); skipped where a clone has
# no such folder
set(ELBOWCAL_REALDATA_DIR "${PROJECT_SOURCE_DIR}/../shared/realdata" CACHE PATH
    "real recordings with index.json (the realdata test)")
find_program(ELBOWCAL_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
# under the sanitizers the real recordings take about ten times as long (the realdata test 200 to
# 300 s on two busy cores): their timeout three times the Release build's
set(ELBOWCAL_REALDATA_TIMEOUT 300)
if(ELBOWCAL_SANITIZE)
  set(ELBOWCAL_REALDATA_TIMEOUT 900)
endif()
add_test(NAME realdata
         COMMAND ${ELBOWCAL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/realdata.py --check --no-plots
                 --skip-code 77 --data ${ELBOWCAL_REALDATA_DIR} --elbowcal $<TARGET_FILE:elbowcal>)
set_tests_properties(realdata PROPERTIES LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT ${ELBOWCAL_REALDATA_TIMEOUT})
# the simulator's soft pad beside the real foam pads (wobble spectrum, verdicts, answers)
add_test(NAME realdata_soft_pad
         COMMAND ${ELBOWCAL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/soft_pad.py --check
                 --skip-code 77 --data ${ELBOWCAL_REALDATA_DIR} --elbowcal $<TARGET_FILE:elbowcal>)
set_tests_properties(realdata_soft_pad PROPERTIES LABELS realdata SKIP_RETURN_CODE 77
                     TIMEOUT ${ELBOWCAL_REALDATA_TIMEOUT})
# every heading model, loss and switch on the seg2-seg4 recordings: within the bound or refused
# (about a minute: pwl and spline with the low-pass candidates; label slow, not under sanitizers)
add_test(NAME realdata_options
         COMMAND ${ELBOWCAL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/realdata.py --check --no-plots
                 --options --skip-code 77 --data ${ELBOWCAL_REALDATA_DIR}
                 --elbowcal $<TARGET_FILE:elbowcal>)
set_tests_properties(realdata_options PROPERTIES LABELS "realdata;slow" SKIP_RETURN_CODE 77
                     TIMEOUT 600)

# the online calibrator on the chain recordings: ready within 20 s, within 1.5 times offline's
# error against the reference as recorded and twice against the aligned one; label slow (not
# under sanitizers, where it takes longer than its timeout)
add_test(NAME realdata_online
         COMMAND ${ELBOWCAL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/realdata.py --check --no-plots
                 --online --skip-code 77 --data ${ELBOWCAL_REALDATA_DIR}
                 --elbowcal $<TARGET_FILE:elbowcal>)
set_tests_properties(realdata_online PROPERTIES LABELS "realdata;slow" SKIP_RETURN_CODE 77
                     TIMEOUT 300)

# a real Slurm: the one that answers sinfo, or the script's own single-node cluster (root)
add_test(NAME slurm_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh)
set_tests_properties(slurm_test PROPERTIES LABELS slurm RUN_SERIAL TRUE TIMEOUT 600)
# installed as a library and found by find_package (builds a small consumer: about 30 s)
add_test(NAME install_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install_test PROPERTIES TIMEOUT 600)
# the hinge model on the RepoIMU pendulum (tools/pendulum.py --check: seg1-seg2 within 2 deg of
# the optical hinge angle from 6d and 9d); label slow (15k samples a pair), not under sanitizers
add_test(NAME realdata_hinge
         COMMAND ${ELBOWCAL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/pendulum.py --check
                 --skip-code 77 --data ${ELBOWCAL_REALDATA_DIR} --elbowcal $<TARGET_FILE:elbowcal>)
set_tests_properties(realdata_hinge PROPERTIES LABELS "realdata;slow" SKIP_RETURN_CODE 77
                     TIMEOUT 300)
