# Everything of the worker but main(), so tests link the same code the binary runs.
find_package(ZLIB REQUIRED)  # zlib1g-dev: kept game logs are gzip-compressed

add_library(dca_worker_lib
  connection.cpp
  cores.cpp
  runner_factory.cpp
  session.cpp
  signals.cpp
  slot_pool.cpp
  runners/game_dir.cpp
  runners/game_logs.cpp
  runners/game_namespace.cpp
  runners/log_name.cpp
  runners/ports.cpp
  runners/process.cpp
  runners/rcss_runner.cpp
  runners/server_output.cpp
)
target_link_libraries(dca_worker_lib PUBLIC dca_common PRIVATE ZLIB::ZLIB)

add_executable(dca-worker main.cpp)
target_link_libraries(dca-worker PRIVATE dca_worker_lib CLI11::CLI11)
