add_library(dca_common
  config.cpp
  config_batch.cpp
  config_effective.cpp
  config_experiment.cpp
  config_fields.cpp
  config_operation.cpp
  config_rcss.cpp
  config_search.cpp
  config_surrogate.cpp
  constraint.cpp
  design_point.cpp
  logging.cpp
  random.cpp
  sequential.cpp
  statistics.cpp
  surrogate.cpp
  transport/curve.cpp
  wire/messages.cpp
)
target_include_directories(dca_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dca_common PUBLIC nlohmann_json::nlohmann_json spdlog::spdlog cppzmq
  PkgConfig::ZMQ Threads::Threads)
