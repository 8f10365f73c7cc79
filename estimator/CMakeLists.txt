# The estimator: the seed's calibration, heading tracking and joint angles. Eigen and Ceres only.
add_library(elbowcal_estimator refusal.cc options.cc hinge.cc gyro_lowpass.cc joint_constraint.cc
  heading_path.cc heading_rts.cc heading_smoother.cc axis_refinement.cc heading_choice.cc
  pipeline_hinge.cc screening.cc calibration.cc flexible_heading.cc online.cc ceres_solver.cc heading_tracker.cc joint_angles.cc pipeline.cc)
target_link_libraries(elbowcal_estimator PUBLIC elbowcal_common elbowcal_fusion Eigen3::Eigen PRIVATE Ceres::ceres)
