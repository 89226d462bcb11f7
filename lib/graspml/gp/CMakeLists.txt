# NLopt (Debian libnlopt-dev): L-BFGS with bounds for the hyperparameters.
find_path(NLOPT_INCLUDE_DIR NAMES nlopt.h REQUIRED)
find_library(NLOPT_LIBRARY NAMES nlopt REQUIRED)
graspml_module(gp DEPS graspml::data Eigen3::Eigen ${OpenCV_LIBS})
target_include_directories(graspml_gp PRIVATE ${NLOPT_INCLUDE_DIR})
target_link_libraries(graspml_gp PRIVATE ${NLOPT_LIBRARY})
# sqrt without errno lets the prediction kernels vectorise (predict_kernels.cpp)
target_compile_options(graspml_gp PRIVATE -fno-math-errno -fopenmp-simd)
