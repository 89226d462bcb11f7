# Planner (thesis chapter 5). Object models: the analytic 2-D model of 5.3.1
# (always) and, when lib/graspml/gp is part of the build, the GP object models
# of 5.3.2 through gp_adapter.cpp. OpenCV draws the posterior plots.
set(_plan_deps graspml::util Eigen3::Eigen ${OpenCV_LIBS})
if(TARGET graspml_gp)
  list(APPEND _plan_deps graspml::gp)
endif()
graspml_module(plan DEPS ${_plan_deps})
if(TARGET graspml_gp)
  target_compile_definitions(graspml_plan PUBLIC GRASPML_PLAN_HAS_GP=1)
endif()
