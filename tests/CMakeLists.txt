find_package(GTest REQUIRED)
include(GoogleTest)

# nbvgrasp_add_test(<name> SOURCES ... LIBS ...): one GoogleTest binary, tests discovered by ctest.
function(nbvgrasp_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE NBVGRASP_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                             NBVGRASP_TEST_BINARY="$<TARGET_FILE:nbvgrasp>")
  nbvgrasp_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "NBVGRASP_DATA_DIR=${PROJECT_SOURCE_DIR}/data")
endfunction()

nbvgrasp_add_test(core_test SOURCES core_test.cpp LIBS nbvgrasp_core)
nbvgrasp_add_test(eval_test SOURCES eval_test.cpp LIBS nbvgrasp_eval)
nbvgrasp_add_test(cli_test SOURCES cli_test.cpp LIBS nbvgrasp_core)
add_dependencies(cli_test nbvgrasp)
nbvgrasp_add_test(perception_tsdf_test SOURCES perception_tsdf_test.cpp LIBS nbvgrasp_perception)
nbvgrasp_add_test(perception_semantic_test SOURCES perception_semantic_test.cpp LIBS nbvgrasp_perception)
nbvgrasp_add_test(perception_detector_test SOURCES perception_detector_test.cpp LIBS nbvgrasp_perception opencv_core opencv_imgcodecs)
