# A project outside packetgrid's build that uses it as an installed package.
cmake_minimum_required(VERSION 3.25)
project(packetgrid_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(packetgrid 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE packetgrid::sim packetgrid::net)
