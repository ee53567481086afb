add_executable(dca-worker main.cpp)
target_link_libraries(dca-worker PRIVATE dca_common CLI11::CLI11)
