# Tools shipped with grasp-ml. graspml-hw-emulator: a DSACON32m tactile
# controller on a pseudo-terminal and a WSG gripper on 127.0.0.1, speaking the
# Weiss protocols byte for byte, with fault injection (docs/hardware.md).
if(TARGET graspml_hw)
  add_executable(graspml-hw-emulator hw_emulator.cpp)
  target_link_libraries(graspml-hw-emulator PRIVATE graspml::hw CLI11::CLI11)
  install(TARGETS graspml-hw-emulator RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
