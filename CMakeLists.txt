cmake_minimum_required(VERSION 3.18)
project(gtc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
# no native-CPU arch flags (AVX and friends): Eigen's alignment would differ from the prebuilt libpinocchio

if(DEFINED SKBUILD)
  set(gtc_python_default ON)
else()
  set(gtc_python_default OFF)
endif()
option(GTC_BUILD_PYTHON "Build the nanobind extension gtc._core" ${gtc_python_default})
option(GTC_BUILD_TESTS "Build the C++ tests (GoogleTest, ctest)" OFF)
if(GTC_BUILD_PYTHON)
  set(GTC_PYTHON_COMPONENTS Development.Module)
endif()

# Pinocchio, Eigen and urdfdom come from the pin / cmeel wheels installed in
# the Python environment: ask that environment where their prefix is
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter ${GTC_PYTHON_COMPONENTS})
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE GTC_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
  RESULT_VARIABLE cmeel_result)
if(cmeel_result EQUAL 0 AND EXISTS "${GTC_CMEEL_PREFIX}")
  list(APPEND CMAKE_PREFIX_PATH "${GTC_CMEEL_PREFIX}")
endif()
find_package(pinocchio REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(console_bridge REQUIRED)

add_library(gtc_core STATIC cpp/src/robot.cpp cpp/src/dynamics.cpp cpp/src/tree_dynamics.cpp cpp/src/regressor.cpp cpp/src/adaptive.cpp cpp/src/timing.cpp cpp/src/controller.cpp cpp/src/baselines.cpp cpp/src/observer.cpp cpp/src/plant.cpp cpp/src/elastic_plant.cpp cpp/src/rollout.cpp cpp/src/task_controller.cpp)
add_library(gtc::gtc_core ALIAS gtc_core)
target_include_directories(gtc_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(gtc_core
  PUBLIC pinocchio::pinocchio_default pinocchio::pinocchio_parsers
  PRIVATE tinyxml2::tinyxml2 console_bridge::console_bridge)
target_compile_options(gtc_core PRIVATE -Wall -Wextra)
set_target_properties(gtc_core PROPERTIES EXPORT_NAME gtc)

# the C++ package: find_package(gtc) then target gtc::gtc. A plain CMake
# install installs it; inside the Python wheel it is the opt-in component
# gtc_cpp (cmake --install <build> --component gtc_cpp --prefix <dir>)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
if(DEFINED SKBUILD)
  set(gtc_cpp_optional EXCLUDE_FROM_ALL)
endif()
install(TARGETS gtc_core EXPORT gtcTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT gtc_cpp ${gtc_cpp_optional})
install(DIRECTORY cpp/include/gtc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  COMPONENT gtc_cpp ${gtc_cpp_optional})
install(EXPORT gtcTargets NAMESPACE gtc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gtc
  COMPONENT gtc_cpp ${gtc_cpp_optional})
configure_package_config_file(cmake/gtcConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/gtcConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gtc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/gtcConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gtcConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/gtcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gtc COMPONENT gtc_cpp ${gtc_cpp_optional})

if(GTC_BUILD_PYTHON)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
  find_package(nanobind CONFIG REQUIRED)
  nanobind_add_module(_core NB_STATIC cpp/bindings/core.cpp)
  target_link_libraries(_core PRIVATE gtc_core)
  # the installed extension (site-packages/gtc/) finds libpinocchio in the wheel's prefix
  set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
  install(TARGETS _core LIBRARY DESTINATION gtc)
  # typed stubs for the extension (the package ships py.typed)
  nanobind_add_stub(_core_stub MODULE _core OUTPUT _core.pyi
    PYTHON_PATH $<TARGET_FILE_DIR:_core> DEPENDS _core)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION gtc)
endif()

if(GTC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(gtc_tests cpp/tests/test_dynamics.cpp cpp/tests/test_realtime.cpp cpp/tests/test_elastic.cpp)
  target_link_libraries(gtc_tests PRIVATE gtc_core GTest::gtest GTest::gtest_main)
  # arms of the example-robot-data wheel
  target_compile_definitions(gtc_tests PRIVATE
    GTC_ROBOTS_DIR="${GTC_CMEEL_PREFIX}/share/example-robot-data/robots")
  include(GoogleTest)
  gtest_discover_tests(gtc_tests DISCOVERY_TIMEOUT 60)
  # the regressor and the adaptive controller (own executable: it counts allocations)
  add_executable(gtc_adaptive_tests cpp/tests/test_adaptive.cpp)
  target_link_libraries(gtc_adaptive_tests PRIVATE gtc_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(gtc_adaptive_tests PRIVATE
    GTC_ROBOTS_DIR="${GTC_CMEEL_PREFIX}/share/example-robot-data/robots")
  gtest_discover_tests(gtc_adaptive_tests DISCOVERY_TIMEOUT 60)
  # a separate project finds the installed package and runs the example loop
  add_test(NAME cpp_package_consumer
    COMMAND ${CMAKE_COMMAND}
      -DGTC_BUILD_DIR=${CMAKE_CURRENT_BINARY_DIR}
      -DGTC_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
      -DGTC_PREFIX_PATH=${GTC_CMEEL_PREFIX}
      -DGTC_URDF=${GTC_CMEEL_PREFIX}/share/example-robot-data/robots/panda_description/urdf/panda.urdf
      -P ${CMAKE_CURRENT_SOURCE_DIR}/cpp/tests/consumer.cmake)
  set_tests_properties(cpp_package_consumer PROPERTIES TIMEOUT 600)
  # forward dynamics against Pinocchio's ABA, and its allocation guard (own
  # executable: alloc_counter.hpp goes into exactly one translation unit)
  add_executable(gtc_forward_dynamics_tests cpp/tests/test_forward_dynamics.cpp)
  target_link_libraries(gtc_forward_dynamics_tests PRIVATE gtc_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(gtc_forward_dynamics_tests PRIVATE
    GTC_ROBOTS_DIR="${GTC_CMEEL_PREFIX}/share/example-robot-data/robots")
  gtest_discover_tests(gtc_forward_dynamics_tests DISCOVERY_TIMEOUT 60)
  # the C++ benchmark (run by make bench, smoke-tested by pytest). It links the
  # mujoco wheel's libmujoco, when there is one, to time mj_step in the same
  # process as gtc's loop
  add_executable(bench_core benchmarks/bench_core.cpp)
  target_link_libraries(bench_core PRIVATE gtc_core)
  target_include_directories(bench_core PRIVATE cpp/tests)
  execute_process(COMMAND "${Python_EXECUTABLE}" -c
      "import importlib.util as u; s = u.find_spec('mujoco'); print(s.submodule_search_locations[0])"
    OUTPUT_VARIABLE GTC_MUJOCO_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  file(GLOB GTC_MUJOCO_LIB "${GTC_MUJOCO_DIR}/libmujoco.so*")
  if(GTC_MUJOCO_LIB AND EXISTS "${GTC_MUJOCO_DIR}/include/mujoco/mujoco.h")
    list(GET GTC_MUJOCO_LIB 0 GTC_MUJOCO_LIB)
    target_include_directories(bench_core SYSTEM PRIVATE "${GTC_MUJOCO_DIR}/include")
    target_link_libraries(bench_core PRIVATE "${GTC_MUJOCO_LIB}")
    target_compile_definitions(bench_core PRIVATE GTC_BENCH_MUJOCO)
  else()
    message(STATUS "bench_core: no mujoco wheel found; built without the MuJoCo pairs")
  endif()
  # the elastic-plant benchmark (its own target: benchmarks/bench_elastic.cpp)
  add_executable(bench_elastic benchmarks/bench_elastic.cpp)
  target_link_libraries(bench_elastic PRIVATE gtc_core)
endif()
