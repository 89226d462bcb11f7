graspml_module(hw DEPS graspml::data Threads::Threads)
