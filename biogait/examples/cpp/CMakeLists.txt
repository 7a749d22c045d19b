# A C++ program that links a biogait model through its CMake package.
#   biogait build --out PREFIX
#   cmake -S biogait/examples/cpp -B build -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build
#   build/model_example_cpp q_1 ... q_9 qd_1 ... qd_9
cmake_minimum_required(VERSION 3.16)
project(biogait_model_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(amini2025 REQUIRED)
add_executable(model_example_cpp main.cpp)
target_link_libraries(model_example_cpp PRIVATE amini2025::amini2025)
