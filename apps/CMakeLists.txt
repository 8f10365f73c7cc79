add_executable(elbowcal elbowcal_main.cc commands.cc)
target_compile_definitions(elbowcal PRIVATE ELBOWCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(elbowcal PRIVATE elbowcal_runner CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json)
