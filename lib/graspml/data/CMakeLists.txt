graspml_module(data DEPS graspml::util Eigen3::Eigen)
target_include_directories(graspml_data PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(graspml_data PRIVATE ${HDF5_C_LIBRARIES})
