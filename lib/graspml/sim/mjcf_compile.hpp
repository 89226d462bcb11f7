#pragma once
/// Internal to the sim module: compile MJCF text with the sim module's MuJoCo
/// error/warning handlers installed (errors throw IoError, warnings are only
/// counted in mjData::warning). Defined in sim_driver.cpp, which owns the
/// handlers, so that every MuJoCo model of grasp-ml is loaded the same way.
#include <string>

struct mjModel_;

namespace graspml::sim {

/// Caller owns the result (mj_deleteModel). DataError if MuJoCo rejects it.
mjModel_* compile_mjcf(const std::string& xml);

}  // namespace graspml::sim
