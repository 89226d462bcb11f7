graspml_module(eval DEPS graspml::learn)
# OpenCV only draws the Fig. 4.15 histograms (report.cpp); its headers stay private.
target_include_directories(graspml_eval PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(graspml_eval PRIVATE ${OpenCV_LIBS})
