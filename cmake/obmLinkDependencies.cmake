# The libraries the static SDK archives (obm_common, obm_protocol) link
# privately, as imported targets: a program linking the archives links these
# too. Shared by the build tree and the installed obmConfig.cmake; LCM ships
# no CMake package, so both are found the same way, by find_library. A
# library not found leaves its target undefined (the caller reports it).
foreach(obm_dependency IN ITEMS lcm muparser)
  string(TOUPPER "${obm_dependency}" obm_dependency_upper)
  find_library(${obm_dependency_upper}_LIBRARY ${obm_dependency})
  if(${obm_dependency_upper}_LIBRARY AND NOT TARGET obm::${obm_dependency})
    add_library(obm::${obm_dependency} UNKNOWN IMPORTED)
    set_target_properties(obm::${obm_dependency} PROPERTIES
      IMPORTED_LOCATION "${${obm_dependency_upper}_LIBRARY}")
  endif()
endforeach()
unset(obm_dependency)
unset(obm_dependency_upper)
