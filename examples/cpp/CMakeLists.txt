# A user's own project: find the installed gtc C++ package and build a 1 kHz loop.
#   cmake -S examples/cpp -B build/example \
#     -DCMAKE_PREFIX_PATH="<gtc prefix>;$(python -m cmeel cmake)"
cmake_minimum_required(VERSION 3.18)
project(gtc_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(gtc REQUIRED)
add_executable(tracking_loop tracking_loop.cpp)
target_link_libraries(tracking_loop PRIVATE gtc::gtc)
