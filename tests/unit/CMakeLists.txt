# Each module's tests link that module (and through it, the modules it uses).
foreach(m IN LISTS GRASPML_PRESENT_MODULES)
  graspml_unit_test(${m})
endforeach()
