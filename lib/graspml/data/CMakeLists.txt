graspml_module(data DEPS graspml::util Eigen3::Eigen)
# hdf5_util.hpp is shared with other modules' HDF5 files, so HDF5 is public.
target_include_directories(graspml_data PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(graspml_data PUBLIC ${HDF5_C_LIBRARIES})
target_compile_definitions(graspml_data PUBLIC ${HDF5_DEFINITIONS})
