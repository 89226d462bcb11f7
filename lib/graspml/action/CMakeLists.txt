# Embodiment-independent grasp actions (thesis chapter 3): the abstract state
# machine (ASM) in XML, its validator, the per-platform translator into a
# concrete state machine (CSM) and the runtime that executes it, on the
# kinematic world or on the MuJoCo simulation (sim module) with an optional
# stability model bundle fed on-line (temporal::StreamProcessor).
# pugixml (Debian libpugixml-dev) parses the XML; it stays private to asm.cpp.
find_path(PUGIXML_INCLUDE_DIR pugixml.hpp REQUIRED)
find_library(PUGIXML_LIBRARY pugixml REQUIRED)
graspml_module(action DEPS graspml::util graspml::learn graspml::temporal graspml::sim Eigen3::Eigen)
target_include_directories(graspml_action PRIVATE ${PUGIXML_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(graspml_action PRIVATE ${PUGIXML_LIBRARY} ${OpenCV_LIBS})
