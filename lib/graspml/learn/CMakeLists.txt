graspml_module(learn DEPS graspml::features Eigen3::Eigen)
# libsvm and OpenCV stay behind the adapters in this folder (svm.cpp, adaboost.cpp):
# their headers are private, so no other module sees them.
target_include_directories(graspml_learn PRIVATE ${LIBSVM_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(graspml_learn PRIVATE ${LIBSVM_LIBRARY} ${OpenCV_LIBS})
# The dense SVM evaluator reproduces libsvm's distance sums operation by
# operation, and the k-NN scan must give the same distances in every CPU clone
# of its loop; a fused multiply-add would round differently (svm.cpp, knn.cpp).
set_source_files_properties(svm.cpp svm_solver.cpp knn.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
