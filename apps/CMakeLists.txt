add_executable(elbowcal elbowcal_main.cc commands.cc)
target_link_libraries(elbowcal PRIVATE elbowcal_runner CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json)
