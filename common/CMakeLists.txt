dca_room(dca_common
  FILES
    command_line.h
    config.cpp
    config_batch.cpp
    config_effective.cpp
    config_experiment.cpp
    config_fields.cpp
    config_operation.cpp
    config_process.cpp
    config_rcss.cpp
    config_search.cpp
    config_sections.h
    config_surrogate.cpp
    constraint.cpp
    design_point.cpp
    logging.cpp
    match.h
    random.cpp
    secret_tokens.cpp
    sequential.cpp
    statistics.cpp
    surrogate.cpp
    transport/curve.cpp
    wire/messages.cpp
  LIBRARIES nlohmann_json::nlohmann_json spdlog::spdlog cppzmq PkgConfig::ZMQ Threads::Threads
)
target_include_directories(dca_common PUBLIC ${PROJECT_SOURCE_DIR})

# Child processes and the game programs of the process kind: what the worker's runners and the
# master's in-process evaluator both start (docs/architecture.md).
dca_room(dca_process
  FILES
    process/child_processes.cpp
    process/game_failure.h
    process/game_program.cpp
    process/program_runner.cpp
  ROOMS dca_common
)
