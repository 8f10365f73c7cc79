# Trials, metrics against the truth, sweeps: the only place that uses both sim/ and estimator/.
add_library(elbowcal_runner metrics.cc)
target_link_libraries(elbowcal_runner PUBLIC elbowcal_sim elbowcal_estimator)
