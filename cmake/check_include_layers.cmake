cmake_policy(SET CMP0057 NEW)  # IN_LIST
# ctest: no header or source of a lower layer includes one of a higher layer (docs/design.md "Layout").
#   robdvt_control: core control path robot loop   may include only those
#   robdvt_sim:     sim                             + control
#   robdvt_lcm_nodes: lcm                           + control
#   robdvt_sim_lcm: sim_lcm                         + sim, lcm, control
set(control_folders core control path robot loop)
set(allowed_core ${control_folders})
set(allowed_control ${control_folders})
set(allowed_path ${control_folders})
set(allowed_robot ${control_folders})
set(allowed_loop ${control_folders})
set(allowed_sim ${control_folders} sim)
set(allowed_lcm ${control_folders} lcm)
set(allowed_sim_lcm ${control_folders} sim lcm sim_lcm)
set(violations "")
foreach(folder core control path robot loop sim lcm sim_lcm)
  file(GLOB_RECURSE files ${SOURCE_DIR}/cpp/include/robdvt/${folder}/*.h ${SOURCE_DIR}/cpp/src/${folder}/*.cpp)
  foreach(file ${files})
    file(STRINGS ${file} includes REGEX "#include \"robdvt/[a-z_]+/")
    foreach(line ${includes})
      string(REGEX REPLACE ".*#include \"robdvt/([a-z_]+)/.*" "\\1" included "${line}")
      if(NOT included IN_LIST allowed_${folder})
        string(APPEND violations "\n  ${file}: ${line}")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations)
  message(FATAL_ERROR "a lower layer includes a higher one:${violations}")
endif()
message(STATUS "every include stays within its layer")
