# Planner (thesis chapter 5). Depends only on util + Eigen (+ OpenCV for the
# posterior plots) until lib/graspml/gp lands; the GP adapter is added then.
graspml_module(plan DEPS graspml::util Eigen3::Eigen ${OpenCV_LIBS})
