graspml_module(features DEPS graspml::data Eigen3::Eigen ${OpenCV_LIBS})
target_include_directories(graspml_features PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(graspml_features PRIVATE ${HDF5_C_LIBRARIES})
