find_package(mujoco 2.2 REQUIRED CONFIG)
# Debian libmujoco-dev 2.2.2-3: the imported target lists the libqhull_r include
# folder, which exists only with libqhull-dev, so generation fails; MuJoCo's own
# headers are in /usr/include (shared/notes/mujoco-notes.md).
get_target_property(_mj_inc mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
set(_mj_inc_ok "")
foreach(d IN LISTS _mj_inc)
  if(EXISTS "${d}")
    list(APPEND _mj_inc_ok "${d}")
  endif()
endforeach()
if(NOT _mj_inc_ok)
  set(_mj_inc_ok /usr/include)
endif()
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_mj_inc_ok}")
graspml_module(sim DEPS graspml::hw)
target_link_libraries(graspml_sim PRIVATE mujoco::mujoco)
# plan's world on the simulated hands (plan_world.cpp): sim comes after plan in
# the module order, so it implements plan::World when plan is in the build.
if(TARGET graspml_plan)
  target_link_libraries(graspml_sim PUBLIC graspml::plan)
  target_compile_definitions(graspml_sim PUBLIC GRASPML_SIM_HAS_PLAN=1)
endif()
