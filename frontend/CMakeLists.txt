# what the front ends (the CLI, Python, a C++ caller) say to a user: the refusals' words
add_library(elbowcal_frontend refusal_messages.cc)
target_link_libraries(elbowcal_frontend PUBLIC elbowcal_estimator PRIVATE fmt::fmt)
