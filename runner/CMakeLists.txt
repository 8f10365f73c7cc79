# Trials, metrics against the truth, sweeps: the only place that uses both sim/ and estimator/.
add_library(elbowcal_runner metrics.cc trial.cc sweep.cc gates.cc results_io.cc)
target_link_libraries(elbowcal_runner PUBLIC elbowcal_sim elbowcal_estimator elbowcal_frontend nlohmann_json::nlohmann_json
                      PRIVATE fmt::fmt Threads::Threads)
