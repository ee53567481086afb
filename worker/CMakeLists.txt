find_package(ZLIB REQUIRED)  # zlib1g-dev: kept game logs are gzip-compressed

# Everything of the worker but main(), so tests link the same code the binary runs. It links
# nothing of master/: the two share only the protocol of common/wire.
dca_room(dca_worker_lib
  FILES
    connection.cpp
    cores.cpp
    eintr.h
    options.h
    runner_factory.cpp
    session.cpp
    signals.cpp
    slot_pool.cpp
    runners/game_dir.cpp
    runners/game_logs.cpp
    runners/game_namespace.cpp
    runners/log_name.cpp
    runners/ports.cpp
    runners/rcss_runner.cpp
    runners/server_output.cpp
  ROOMS dca_common dca_process
)
target_link_libraries(dca_worker_lib PRIVATE ZLIB::ZLIB)

dca_room(dca-worker EXECUTABLE FILES main.cpp ROOMS dca_worker_lib dca_common
         LIBRARIES CLI11::CLI11)
