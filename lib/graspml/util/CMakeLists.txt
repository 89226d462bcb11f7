graspml_module(util DEPS nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(graspml_util PRIVATE GRASPML_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
