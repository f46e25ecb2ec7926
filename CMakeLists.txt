cmake_minimum_required(VERSION 3.22)
project(robdvt LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# The project interpreter (the venv, -DPython_EXECUTABLE) for robdvt._core; found first so that
# pybind11 uses it rather than the interpreter-only Python3 that kdl_parser's config finds.
find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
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
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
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
target_include_directories(robdvt_lcm INTERFACE ${LCMGEN_DIR}/cpp)
target_link_libraries(robdvt_lcm INTERFACE PkgConfig::LCM)
add_dependencies(robdvt_lcm robdvt_lcmtypes)

# ---------------------------------------------------------------- C++ core
# One library from every source under cpp/src (layout = architecture, see DESIGN.md).
file(GLOB_RECURSE ROBDVT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cpp/src/*.cpp)
add_library(robdvt_core STATIC ${ROBDVT_CORE_SOURCES})
target_include_directories(robdvt_core PUBLIC ${CMAKE_SOURCE_DIR}/cpp/include)
target_compile_definitions(robdvt_core PUBLIC ROBDVT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(robdvt_core PUBLIC
  Eigen3::Eigen ${orocos_kdl_LIBRARIES} ${kdl_parser_LIBRARIES} ${urdfdom_LIBRARIES}
  mujoco::mujoco yaml-cpp robdvt_lcm Threads::Threads)
target_include_directories(robdvt_core PUBLIC ${orocos_kdl_INCLUDE_DIRS} ${kdl_parser_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
if(OSMESA_FOUND)
  target_link_libraries(robdvt_core PUBLIC PkgConfig::OSMESA)
  target_compile_definitions(robdvt_core PUBLIC ROBDVT_HAVE_OSMESA=1)
endif()

# ---------------------------------------------------------------- executables
file(GLOB ROBDVT_APPS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cpp/apps/*.cpp)
foreach(app_source ${ROBDVT_APPS})
  get_filename_component(app_name ${app_source} NAME_WE)
  add_executable(${app_name} ${app_source})
  target_link_libraries(${app_name} PRIVATE robdvt_core)
endforeach()

# ---------------------------------------------------------------- Python module robdvt._core
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB ROBDVT_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cpp/bindings/*.cpp)
pybind11_add_module(_core ${ROBDVT_BINDING_SOURCES})
target_link_libraries(_core PRIVATE robdvt_core)
# Into the package by default; a second build tree can put its own elsewhere and point
# ROBDVT_CORE_DIR at it (python/robdvt/__init__.py) so that build trees do not overwrite each other.
set(ROBDVT_CORE_OUTPUT_DIR ${CMAKE_SOURCE_DIR}/python/robdvt CACHE PATH "where robdvt._core is built")
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ROBDVT_CORE_OUTPUT_DIR})

# ---------------------------------------------------------------- tests
enable_testing()
include(GoogleTest)
file(GLOB ROBDVT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/cpp/test_*.cpp)
foreach(test_source ${ROBDVT_TEST_SOURCES})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE robdvt_core GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${test_name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endforeach()
