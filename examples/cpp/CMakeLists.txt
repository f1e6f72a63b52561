# A program of your own on the installed vvc package: the experiment as a
# library call, no trainer. Build it against an installation:
#
#   cmake --install build --prefix /opt/vvc
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=/opt/vvc
#   cmake --build build-example
#   build-example/train_short --days days.csv
#
# (scripts/ci_install.sh does exactly this and compares the days with the
# trainer's and vvc.train's.)
cmake_minimum_required(VERSION 3.25)
project(vvc_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(vvc 0.1 CONFIG REQUIRED)

add_executable(train_short train_short.cpp)
target_link_libraries(train_short PRIVATE vvc::experiment)
