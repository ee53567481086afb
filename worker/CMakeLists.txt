# Everything of the worker but main(), so tests link the same code the binary runs.
add_library(dca_worker_lib
  connection.cpp
  cores.cpp
  runner_factory.cpp
  session.cpp
  signals.cpp
  slot_pool.cpp
)
target_link_libraries(dca_worker_lib PUBLIC dca_common)

add_executable(dca-worker main.cpp)
target_link_libraries(dca-worker PRIVATE dca_worker_lib CLI11::CLI11)
