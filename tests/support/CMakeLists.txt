# What the tests and the benchmarks share: child processes, scratch directories, whole files,
# free ports (process.h). It links nothing of dca, so every test and benchmark can use it.
add_library(dca_test_support STATIC process.cpp)
target_include_directories(dca_test_support PUBLIC ${PROJECT_SOURCE_DIR})
