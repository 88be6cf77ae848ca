# A project outside segcat's tree that uses the installed package (tests/package/run_consumer.sh).
cmake_minimum_required(VERSION 3.25)
project(segcat_consumer LANGUAGES CXX)
find_package(segcat 0.2 CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE segcat::segcat)
