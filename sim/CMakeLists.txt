# The simulator: MuJoCo arm model, motions, sensor errors, scenarios.
add_library(elbowcal_sim scenario.cc motion.cc magnetic.cc simulator.cc)
# (elbowcal_estimator for the scenario's estimator options, PipelineParams)
target_link_libraries(elbowcal_sim PUBLIC elbowcal_common elbowcal_estimator yaml-cpp mujoco::mujoco
                      PRIVATE elbowcal_fusion nlohmann_json::nlohmann_json)

