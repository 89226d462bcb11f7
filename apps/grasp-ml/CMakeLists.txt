# The grasp-ml executable: main.cpp + one file per verb in commands/.
# A verb is compiled only when the module it needs is part of the build, so a
# build restricted with GRASPML_ONLY_MODULES (or a module still being written)
# still gives a working executable with the other verbs.
set(GRASPML_VERB_MODULES
  ingest=data info=data record=sim extract=features show=features train=learn predict=learn
  export=learn eval=eval drift=drift eval_continuous=temporal stream=temporal gp=gp plan=plan action=action)
file(GLOB _cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
set(GRASPML_COMMAND_SOURCES "")
foreach(src IN LISTS _cmd_sources)
  get_filename_component(verb ${src} NAME_WE)
  set(needed "")
  foreach(pair IN LISTS GRASPML_VERB_MODULES)
    string(REPLACE "=" ";" kv ${pair})
    list(GET kv 0 k)
    list(GET kv 1 v)
    if(verb STREQUAL k OR verb MATCHES "^${k}_")
      set(needed ${v})
    endif()
  endforeach()
  if(needed STREQUAL "" OR needed IN_LIST GRASPML_PRESENT_MODULES)
    list(APPEND GRASPML_COMMAND_SOURCES ${src})
  endif()
endforeach()

add_executable(grasp-ml main.cpp ${GRASPML_COMMAND_SOURCES})
target_include_directories(grasp-ml PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grasp-ml PRIVATE graspml::graspml CLI11::CLI11)
foreach(m IN LISTS GRASPML_PRESENT_MODULES)
  string(TOUPPER ${m} M)
  target_compile_definitions(grasp-ml PRIVATE GRASPML_HAS_${M}=1)
endforeach()
install(TARGETS grasp-ml RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/grasp-ml/configs)
