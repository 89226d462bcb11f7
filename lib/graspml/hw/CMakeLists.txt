graspml_module(hw DEPS graspml::data Threads::Threads)
# plan's world over the JSON-Lines bridge (plan_world.cpp): hw comes after plan
# in the module order, so it implements plan::World when plan is in the build.
if(TARGET graspml_plan)
  target_link_libraries(graspml_hw PUBLIC graspml::plan)
  target_compile_definitions(graspml_hw PUBLIC GRASPML_HW_HAS_PLAN=1)
endif()
