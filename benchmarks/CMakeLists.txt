find_package(benchmark REQUIRED)
# Benchmark binaries land in build/benchmarks/.
function(nbvgrasp_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  nbvgrasp_warnings(${name})
endfunction()
nbvgrasp_add_benchmark(bm_perception SOURCES bm_perception.cpp LIBS nbvgrasp_perception)
