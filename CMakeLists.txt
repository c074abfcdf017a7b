cmake_minimum_required(VERSION 3.18)
project(nbvgrasp VERSION 0.1.0 LANGUAGES CXX)

# Release by default: a Debug build of the ray casting kernels is ~100x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(NBVGRASP_BUILD_TESTS "Build the GoogleTest suite" ON)
# Engines and heavy optional parts. Without Simbody only the `ode` engine is registered.
option(NBVGRASP_WITH_SIMBODY "Build the Simbody physics backend (libsimbody-dev)" ON)
# Without it, calib reads and writes calibration files only: no `calibrate` command (Ceres, OpenCV
# calib3d and aruco are not needed).
option(NBVGRASP_WITH_CALIB "Build the hand-eye calibration solvers and `nbvgrasp calibrate`" ON)
# CGAL ground truth (eval). The scene generator's occlusion test, the trial's ground truth and
# everything above them need it: without it only the libraries up to physics and the engines are
# built (no loop, experiment, replay, CLI, tests or benchmarks).
option(NBVGRASP_WITH_EVAL "Build the CGAL ground truth (eval) and everything that needs it" ON)
option(NBVGRASP_BUILD_BENCHMARKS "Build the Google Benchmark kernels" ON)
option(NBVGRASP_WITH_OPEN3D "Compare TSDF integration against Open3D in the benchmarks" OFF)
# The `vgn` grasp detector runs VGN's network on LibTorch (Debian: libtorch-dev). AUTO builds it when
# LibTorch is found; without it everything else builds and `vgn` reports how to get it.
set(NBVGRASP_WITH_TORCH AUTO CACHE STRING "Build the vgn grasp detector with LibTorch: AUTO, ON or OFF")
set_property(CACHE NBVGRASP_WITH_TORCH PROPERTY STRINGS AUTO ON OFF)
option(NBVGRASP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NBVGRASP_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (clang only; scripts/fuzz.sh)" OFF)

if(NBVGRASP_SANITIZE)
  # Every finding aborts, so a test with undefined behaviour fails instead of printing and passing.
  add_compile_options(-fsanitize=address,undefined -fsanitize=float-cast-overflow -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fsanitize=float-cast-overflow -fno-sanitize-recover=all)
endif()
if(NBVGRASP_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NBVGRASP_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++-14, or run scripts/fuzz.sh")
  endif()
  # Libraries get coverage instrumentation and the sanitizers; only the fuzz executables link libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
set(NBVGRASP_OPENCV_COMPONENTS core imgproc imgcodecs)
if(NBVGRASP_WITH_CALIB)
  list(APPEND NBVGRASP_OPENCV_COMPONENTS calib3d aruco)
  find_package(Ceres 2.1 REQUIRED)
endif()
find_package(OpenCV 4.6 REQUIRED COMPONENTS ${NBVGRASP_OPENCV_COMPONENTS})
if(NBVGRASP_WITH_EVAL)
  find_package(CGAL REQUIRED)
endif()
if(NBVGRASP_WITH_SIMBODY)
  find_package(Simbody REQUIRED)
endif()
message(STATUS "nbvgrasp: Simbody backend: ${NBVGRASP_WITH_SIMBODY}; calibration solvers: "
               "${NBVGRASP_WITH_CALIB}; ground truth and the loop: ${NBVGRASP_WITH_EVAL}")
find_package(TBB REQUIRED)
# The learned grasp quality (grasp::GraspQualityModel; Debian: libxgboost-dev), C API only, headers only
# inside src/grasp/grasp_quality_model.cpp. Not find_package(xgboost): Debian's xgboost-config.cmake also
# imports the `xgboost` executable and stops with a fatal error unless the separate `xgboost` package is
# installed.
find_path(NBVGRASP_XGBOOST_INCLUDE_DIR xgboost/c_api.h REQUIRED)
find_library(NBVGRASP_XGBOOST_LIBRARY xgboost REQUIRED)
file(STRINGS "${NBVGRASP_XGBOOST_INCLUDE_DIR}/xgboost/version_config.h" _xgb_ver REGEX "define XGBOOST_VER_(MAJOR|MINOR) ")
string(REGEX REPLACE ".*MAJOR ([0-9]+).*MINOR ([0-9]+).*" "\\1.\\2" NBVGRASP_XGBOOST_VERSION "${_xgb_ver}")
if(NBVGRASP_XGBOOST_VERSION VERSION_LESS 1.7)
  message(FATAL_ERROR "XGBoost ${NBVGRASP_XGBOOST_VERSION} found, 1.7 or newer needed (libxgboost-dev)")
endif()
add_library(nbvgrasp_xgboost INTERFACE IMPORTED)
set_target_properties(nbvgrasp_xgboost PROPERTIES INTERFACE_LINK_LIBRARIES "${NBVGRASP_XGBOOST_LIBRARY}"
                                                  INTERFACE_INCLUDE_DIRECTORIES "${NBVGRASP_XGBOOST_INCLUDE_DIR}")
message(STATUS "nbvgrasp: XGBoost ${NBVGRASP_XGBOOST_VERSION}: ${NBVGRASP_XGBOOST_LIBRARY}")
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

# AUTO leaves LibTorch out of sanitizer and fuzzer builds: it is not instrumented and its thread
# pools' start-up allocations would be reported as leaks. ON forces it in.
set(NBVGRASP_HAVE_TORCH OFF)
if(NBVGRASP_WITH_TORCH STREQUAL "ON")
  find_package(Torch REQUIRED)
elseif(NBVGRASP_WITH_TORCH STREQUAL "AUTO" AND NOT NBVGRASP_SANITIZE AND NOT NBVGRASP_BUILD_FUZZERS)
  find_package(Torch QUIET)
elseif(NOT NBVGRASP_WITH_TORCH MATCHES "^(AUTO|OFF)$")
  message(FATAL_ERROR "NBVGRASP_WITH_TORCH must be AUTO, ON or OFF, got '${NBVGRASP_WITH_TORCH}'")
endif()
if(TORCH_FOUND)
  set(NBVGRASP_HAVE_TORCH ON)
endif()
message(STATUS "nbvgrasp: vgn grasp detector (LibTorch): ${NBVGRASP_HAVE_TORCH}")

# yaml-cpp 0.7 on Debian exports the plain target name.
if(TARGET yaml-cpp::yaml-cpp)
  set(NBVGRASP_YAML_TARGET yaml-cpp::yaml-cpp)
else()
  set(NBVGRASP_YAML_TARGET yaml-cpp)
endif()

# Warnings for project code only; third-party headers come in as SYSTEM includes.
function(nbvgrasp_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endfunction()

include(GNUInstallDirs)

# nbvgrasp_install_library(<target> <export name>): installed as a static library and exported as
# nbvgrasp::<export name> (nbvgraspConfig.cmake); usable as that name inside this build too.
function(nbvgrasp_install_library target export_name)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
  add_library(nbvgrasp::${export_name} ALIAS ${target})
  install(TARGETS ${target} EXPORT nbvgraspTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()

# nbvgrasp_add_module(<name> SOURCES ... DEPS ... PRIVATE_DEPS ...) -> library nbvgrasp_<name>,
# exported as nbvgrasp::<name>. DEPS are the modules (and libraries) it may include; the
# dependency order of docs/DESIGN.md section 1 is what these lists say.
function(nbvgrasp_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(nbvgrasp_${name} STATIC ${ARG_SOURCES})
  target_include_directories(nbvgrasp_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                     $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(nbvgrasp_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  nbvgrasp_warnings(nbvgrasp_${name})
  nbvgrasp_install_library(nbvgrasp_${name} ${name})
endfunction()

add_subdirectory(src)
add_subdirectory(backends)
if(NOT NBVGRASP_WITH_EVAL)
  # The libraries up to physics and the engines only (see NBVGRASP_WITH_EVAL above).
  set(NBVGRASP_BUILD_TESTS OFF)
  set(NBVGRASP_BUILD_BENCHMARKS OFF)
  set(NBVGRASP_BUILD_FUZZERS OFF)
else()
  add_subdirectory(cli)
endif()

if(NBVGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NBVGRASP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(NBVGRASP_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# Installation: headers, the static libraries, the `nbvgrasp` executable and a CMake package
# (find_package(nbvgrasp) -> nbvgrasp::<module> targets; examples/custom_policy uses it).
include(CMakePackageConfigHelpers)
install(DIRECTORY include/nbvgrasp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TARGET nbvgrasp)
  install(TARGETS nbvgrasp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
set(NBVGRASP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/nbvgrasp)
install(EXPORT nbvgraspTargets NAMESPACE nbvgrasp:: DESTINATION ${NBVGRASP_CMAKE_DIR})
configure_package_config_file(cmake/nbvgraspConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/nbvgraspConfig.cmake
                              INSTALL_DESTINATION ${NBVGRASP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/nbvgraspConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/nbvgraspConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/nbvgraspConfigVersion.cmake
        DESTINATION ${NBVGRASP_CMAKE_DIR})
