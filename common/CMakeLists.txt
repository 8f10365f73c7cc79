# Recording, its CSV format and readers, rotation helpers and YAML configuration files: the only
# thing sim/ and estimator/ share.
add_library(elbowcal_common recording.cc rotation.cc formats.cc paths.cc text_fields.cc column_groups.cc option_text.cc
  yaml_config.cc)
target_include_directories(elbowcal_common PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:include> $<INSTALL_INTERFACE:include/elbowcal>)
# the build tree's data files (models/, tools/): the last place FindDataFile looks
target_compile_definitions(elbowcal_common PRIVATE ELBOWCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(elbowcal_common PUBLIC Eigen3::Eigen yaml-cpp)
