graspml_module(drift DEPS graspml::features graspml::data)
# OpenCV only draws the heat maps (report.cpp); its headers stay private.
target_include_directories(graspml_drift PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(graspml_drift PRIVATE ${OpenCV_LIBS})
