cmake_minimum_required(VERSION 3.22)
project(robdvt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
include(GNUInstallDirs)

option(ROBDVT_BUILD_PYTHON "build the Python module robdvt._core (needs pybind11)" ON)
option(BUILD_TESTING "build the GoogleTest suite" ON)

# The project interpreter for robdvt._core: -DPython_EXECUTABLE, else the set-up's .venv when it
# exists (so that a plain `cmake -S . -B build` after `make setup` finds the venv's pybind11),
# else the system's. Found before kdl_parser, whose config looks for an interpreter-only Python3.
if(ROBDVT_BUILD_PYTHON)
  if(NOT Python_EXECUTABLE AND EXISTS ${CMAKE_SOURCE_DIR}/.venv/bin/python)
    set(Python_EXECUTABLE ${CMAKE_SOURCE_DIR}/.venv/bin/python CACHE FILEPATH "interpreter of robdvt._core")
  endif()
  find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
  if(NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
                    OUTPUT_VARIABLE ROBDVT_PYBIND11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(ROBDVT_PYBIND11_DIR)
      set(pybind11_DIR ${ROBDVT_PYBIND11_DIR} CACHE PATH "pybind11's CMake config")
    endif()
  endif()
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(orocos_kdl REQUIRED)
# Debian's kdl_parser CMake config runs ROS 2 ament templates with Python3_EXECUTABLE, which need
# the system interpreter's ament_package (python3-ament-package), not the project venv.
if(EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "interpreter for ament's CMake templates")
endif()
find_package(kdl_parser REQUIRED)
find_package(urdfdom REQUIRED)
find_package(mujoco REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
# HMAC-SHA256 of the authenticated commands (lcm/message_auth.h): OpenSSL's libcrypto (libssl-dev).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(OpenGL COMPONENTS OpenGL)
pkg_check_modules(OSMESA IMPORTED_TARGET osmesa)

# ---------------------------------------------------------------- LCM types
# Generated into the build tree for C++, Python and (when a JDK is present) Java.
file(GLOB ROBDVT_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lcmtypes/*.lcm)
set(LCMGEN_DIR ${CMAKE_BINARY_DIR}/lcmgen)
set(LCMGEN_STAMP ${LCMGEN_DIR}/lcmgen.stamp)
find_program(LCM_GEN lcm-gen REQUIRED)
find_package(Java COMPONENTS Development)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java /usr/local/share/java)
set(LCM_JAVA_ENABLED OFF)
if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND LCM_JAR)
  set(LCM_JAVA_ENABLED ON)
endif()
set(LCMGEN_COMMANDS
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${LCMGEN_DIR}/cpp ${LCMGEN_DIR}/python ${LCMGEN_DIR}/java
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LCMGEN_DIR}/cpp ${LCMGEN_DIR}/python ${LCMGEN_DIR}/java
  COMMAND ${LCM_GEN} --cpp --cpp-hpath ${LCMGEN_DIR}/cpp ${ROBDVT_LCM_TYPES}
  COMMAND ${LCM_GEN} --python --ppath ${LCMGEN_DIR}/python ${ROBDVT_LCM_TYPES})
if(LCM_JAVA_ENABLED)
  list(APPEND LCMGEN_COMMANDS
    COMMAND ${LCM_GEN} --java --jpath ${LCMGEN_DIR}/java ${ROBDVT_LCM_TYPES}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${LCMGEN_DIR}/java/classes
    COMMAND sh -c "${Java_JAVAC_EXECUTABLE} -nowarn -cp ${LCM_JAR} -d ${LCMGEN_DIR}/java/classes ${LCMGEN_DIR}/java/robdvt_lcm/*.java"
    COMMAND ${Java_JAR_EXECUTABLE} cf ${CMAKE_BINARY_DIR}/robdvt_lcm.jar -C ${LCMGEN_DIR}/java/classes .)
endif()
add_custom_command(OUTPUT ${LCMGEN_STAMP}
  ${LCMGEN_COMMANDS}
  COMMAND ${CMAKE_COMMAND} -E touch ${LCMGEN_STAMP}
  DEPENDS ${ROBDVT_LCM_TYPES}
  COMMENT "lcm-gen: C++, Python${LCM_JAVA_ENABLED} types from lcmtypes/")
add_custom_target(robdvt_lcmtypes ALL DEPENDS ${LCMGEN_STAMP})
add_library(robdvt_lcm INTERFACE)
target_include_directories(robdvt_lcm INTERFACE $<BUILD_INTERFACE:${LCMGEN_DIR}/cpp>)
target_link_libraries(robdvt_lcm INTERFACE PkgConfig::LCM)
add_dependencies(robdvt_lcm robdvt_lcmtypes)

# ---------------------------------------------------------------- libraries (docs/design.md "Layout")
# Each library builds from its own folders under cpp/src and may use only the libraries below it;
# the linker checks it (robdvt_control has no MuJoCo, OSMesa or LCM symbol: ctest layering).
#   robdvt_control   core/ control/ path/ robot/ loop/   Eigen, KDL, urdfdom, yaml-cpp, Threads
#   robdvt_sim       sim/        + MuJoCo, OSMesa        (the simulated robot, patient, sensors)
#   robdvt_lcm_nodes lcm/        + LCM                   (LcmBridge, message coding; no MuJoCo)
#   robdvt_sim_lcm   sim_lcm/    sim + lcm_nodes         (the simulated sensors as LCM publishers)
set(ROBDVT_INCLUDE ${CMAKE_SOURCE_DIR}/cpp/include)
set(ROBDVT_INSTALL_DATA_DIR ${CMAKE_INSTALL_FULL_DATADIR}/robdvt)
function(robdvt_library name)
  set(sources)
  foreach(folder ${ARGN})
    file(GLOB folder_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cpp/src/${folder}/*.cpp
         ${CMAKE_SOURCE_DIR}/cpp/src/${folder}/*/*.cpp)
    list(APPEND sources ${folder_sources})
  endforeach()
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${ROBDVT_INCLUDE}>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
endfunction()

robdvt_library(robdvt_control core control path robot loop)
target_compile_definitions(robdvt_control PRIVATE ROBDVT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           ROBDVT_INSTALL_DATA_DIR="${ROBDVT_INSTALL_DATA_DIR}")
target_link_libraries(robdvt_control PUBLIC Eigen3::Eigen ${orocos_kdl_LIBRARIES}
  ${kdl_parser_LIBRARIES} ${urdfdom_LIBRARIES} yaml-cpp Threads::Threads)
target_include_directories(robdvt_control SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS}
  ${kdl_parser_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})

robdvt_library(robdvt_sim sim)
target_link_libraries(robdvt_sim PUBLIC robdvt_control mujoco::mujoco)
if(OSMESA_FOUND)
  target_link_libraries(robdvt_sim PUBLIC PkgConfig::OSMESA)
  target_compile_definitions(robdvt_sim PUBLIC ROBDVT_HAVE_OSMESA=1)
endif()

robdvt_library(robdvt_lcm_nodes lcm)
target_link_libraries(robdvt_lcm_nodes PUBLIC robdvt_control robdvt_lcm OpenSSL::Crypto)

robdvt_library(robdvt_sim_lcm sim_lcm)
target_link_libraries(robdvt_sim_lcm PUBLIC robdvt_sim robdvt_lcm_nodes)

# ---------------------------------------------------------------- executables
add_executable(robdvt_controller ${CMAKE_SOURCE_DIR}/cpp/apps/robdvt_controller.cpp)
target_link_libraries(robdvt_controller PRIVATE robdvt_sim_lcm)
# The window a person can push (GLFW: Debian libglfw3-dev); not part of any library.
pkg_check_modules(GLFW IMPORTED_TARGET glfw3)
if(GLFW_FOUND)
  add_executable(robdvt_viewer ${CMAKE_SOURCE_DIR}/cpp/apps/robdvt_viewer.cpp)
  target_link_libraries(robdvt_viewer PRIVATE robdvt_sim_lcm PkgConfig::GLFW)
endif()

# ---------------------------------------------------------------- Python module robdvt._core
if(ROBDVT_BUILD_PYTHON)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "robdvt._core needs pybind11: run `make setup` (the .venv has it), install "
                        "Debian's pybind11-dev, or configure with -DROBDVT_BUILD_PYTHON=OFF")
  endif()
  file(GLOB ROBDVT_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cpp/bindings/*.cpp)
  pybind11_add_module(_core ${ROBDVT_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE robdvt_sim_lcm)
  # Into the package by default; a second build tree can put its own elsewhere and point
  # ROBDVT_CORE_DIR at it (python/robdvt/__init__.py) so that build trees do not overwrite each other.
  set(ROBDVT_CORE_OUTPUT_DIR ${CMAKE_SOURCE_DIR}/python/robdvt CACHE PATH "where robdvt._core is built")
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ROBDVT_CORE_OUTPUT_DIR})
endif()

# ---------------------------------------------------------------- tests
# tests/cpp/<folder> links the library of that layer: a control test cannot use MuJoCo.
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
  set(ROBDVT_TEST_LIBRARIES_control robdvt_control)
  set(ROBDVT_TEST_LIBRARIES_sim robdvt_sim)
  set(ROBDVT_TEST_LIBRARIES_lcm robdvt_lcm_nodes)
  set(ROBDVT_TEST_LIBRARIES_integration robdvt_sim_lcm)
  # ctest -L unit (make test-fast): the pure laws, the state machine and the LCM decoding; the
  # simulated robot's closed loops and the fuzzers are labelled sim and integration.
  set(ROBDVT_TEST_LABEL_control unit)
  set(ROBDVT_TEST_LABEL_lcm unit)
  set(ROBDVT_TEST_LABEL_sim sim)
  set(ROBDVT_TEST_LABEL_integration integration)
  foreach(layer control sim lcm integration)
    file(GLOB layer_tests CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/cpp/${layer}/test_*.cpp)
    foreach(test_source ${layer_tests})
      get_filename_component(test_name ${test_source} NAME_WE)
      add_executable(${test_name} ${test_source})
      target_include_directories(${test_name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp)
      target_compile_definitions(${test_name} PRIVATE ROBDVT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
      target_link_libraries(${test_name} PRIVATE ${ROBDVT_TEST_LIBRARIES_${layer}} GTest::gtest
                            GTest::gtest_main)
      gtest_discover_tests(${test_name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                           PROPERTIES LABELS ${ROBDVT_TEST_LABEL_${layer}})
    endforeach()
  endforeach()
  # The layering, as the linker sees it: no undefined MuJoCo, OSMesa or LCM symbol in robdvt_control.
  add_test(NAME layering.robdvt_control_has_no_mujoco_osmesa_or_lcm_symbol
           COMMAND ${CMAKE_COMMAND} -DLIBRARY=$<TARGET_FILE:robdvt_control>
                   -P ${CMAKE_SOURCE_DIR}/cmake/check_library_symbols.cmake)
  add_test(NAME layering.no_header_includes_a_higher_layer
           COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                   -P ${CMAKE_SOURCE_DIR}/cmake/check_include_layers.cmake)
  # A downstream CMake project finds the installed robdvt (find_package) and builds against it.
  add_test(NAME install.find_package_robdvt_from_a_downstream_project
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -P ${CMAKE_SOURCE_DIR}/cmake/check_install.cmake)
  set_tests_properties(install.find_package_robdvt_from_a_downstream_project PROPERTIES
                       TIMEOUT 600 RUN_SERIAL TRUE)
endif()

# ---------------------------------------------------------------- install
# `cmake --install build --prefix P`: the controller, the libraries and headers (with the
# generated LCM types), the LCM jar, the models and config, and robdvtConfig.cmake for
# find_package(robdvt) (targets robdvt::robdvt_control, ::robdvt_sim, ::robdvt_lcm_nodes,
# ::robdvt_sim_lcm).
include(CMakePackageConfigHelpers)
set_target_properties(robdvt_lcm PROPERTIES EXPORT_NAME robdvt_lcm_types)
target_include_directories(robdvt_lcm INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
install(TARGETS robdvt_controller RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS robdvt_control robdvt_sim robdvt_lcm_nodes robdvt_sim_lcm robdvt_lcm
        EXPORT robdvtTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${ROBDVT_INCLUDE}/robdvt DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${LCMGEN_DIR}/cpp/robdvt_lcm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/models ${CMAKE_SOURCE_DIR}/config
        DESTINATION ${CMAKE_INSTALL_DATADIR}/robdvt)
if(LCM_JAVA_ENABLED)
  install(FILES ${CMAKE_BINARY_DIR}/robdvt_lcm.jar DESTINATION ${CMAKE_INSTALL_DATADIR}/robdvt)
endif()
install(EXPORT robdvtTargets NAMESPACE robdvt:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/robdvt)
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/robdvtConfig.cmake.in
  ${CMAKE_BINARY_DIR}/robdvtConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/robdvt)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/robdvtConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/robdvtConfig.cmake ${CMAKE_BINARY_DIR}/robdvtConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/robdvt)
