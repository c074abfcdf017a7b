# A project outside nbvgrasp's build that uses the installed package: it registers its own view
# policy and runs a short closed-loop trial with it on ODE.
#
#   cmake --install build --prefix build/install
#   cmake -S examples/custom_policy -B build/example -DCMAKE_PREFIX_PATH=$PWD/build/install
#   cmake --build build/example && build/example/custom_policy
cmake_minimum_required(VERSION 3.18)
project(nbvgrasp_custom_policy LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(nbvgrasp 0.1 REQUIRED)

add_executable(custom_policy main.cpp)
# loop: run_trial and everything below it; backends: register_builtin_backends() (ODE, Simbody).
target_link_libraries(custom_policy PRIVATE nbvgrasp::loop nbvgrasp::backends)
