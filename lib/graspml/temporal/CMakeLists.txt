# Continuous grasp stability (thesis 4.3, 4.5.4): filters, early decisions, the
# continuous evaluation protocol and the real-time stream. Uses only learn
# (and below); the eval module is not required (own sequence-level folds).
graspml_module(temporal DEPS graspml::learn Eigen3::Eigen ${OpenCV_LIBS} Threads::Threads)
target_include_directories(graspml_temporal PRIVATE ${OpenCV_INCLUDE_DIRS})
