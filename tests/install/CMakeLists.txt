# A program outside bagnold's tree that finds the installed package and runs a scene through the
# library (tests/test_install.sh builds it against a fresh install).
cmake_minimum_required(VERSION 3.16)
project(bagnold_consumer LANGUAGES CXX)
find_package(bagnold 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE bagnold::core)
target_compile_definitions(consumer PRIVATE BAGNOLD_DATA_DIR="${bagnold_DATA_DIR}")
