# A vehicle application outside the terraloc tree: find_package(terraloc).
cmake_minimum_required(VERSION 3.22)
project(terraloc_consumer LANGUAGES CXX)
find_package(terraloc 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE terraloc::client)
