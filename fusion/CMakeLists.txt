# Orientation fusion (6D and 9D) of the project's own: Eigen only, no MuJoCo, nothing from sim/.
add_library(elbowcal_fusion orientation_filter.cc recording_fusion.cc)

target_link_libraries(elbowcal_fusion PUBLIC elbowcal_common Eigen3::Eigen)
