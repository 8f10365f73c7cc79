# Recording, its CSV format and rotation helpers: the only thing sim/ and estimator/ share.
add_library(elbowcal_common recording.cc rotation.cc formats.cc)
target_include_directories(elbowcal_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(elbowcal_common PUBLIC Eigen3::Eigen)
