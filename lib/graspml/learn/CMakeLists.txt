graspml_module(learn DEPS graspml::features Eigen3::Eigen)
# libsvm and OpenCV stay behind the adapters in this folder (svm.cpp, adaboost.cpp):
# their headers are private, so no other module sees them.
target_include_directories(graspml_learn PRIVATE ${LIBSVM_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(graspml_learn PRIVATE ${LIBSVM_LIBRARY} ${OpenCV_LIBS})
