# The simulator: MuJoCo arm model, motions, sensor errors, scenarios.
add_library(elbowcal_sim scenario.cc motion.cc magnetic.cc simulator.cc)
target_link_libraries(elbowcal_sim PUBLIC elbowcal_common yaml-cpp mujoco::mujoco
                      PRIVATE elbowcal_fusion nlohmann_json::nlohmann_json)

