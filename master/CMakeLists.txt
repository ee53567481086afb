# Everything of the master but main(), so tests link the same code the binary runs.
add_library(dca_master_lib
  batch/evaluate.cpp
  batch/plan.cpp
  batch/table.cpp
  workers.cpp
  broker/broker.cpp
  broker/outliers.cpp
  cli/batch_commands.cpp
  cli/commands.cpp
  cli/query_commands.cpp
  cli/report_command.cpp
  cli/serve_command.cpp
  evaluation/distributed_evaluator.cpp
  evaluation/local_evaluator.cpp
  evaluation/table_evaluator.cpp
  local_workers.cpp
  query/export.cpp
  query/formats.cpp
  query/matches.cpp
  query/status.cpp
  query/text.cpp
  query/workers.cpp
  report/graphviz.cpp
  report/html.cpp
  report/opponents.cpp
  report/plot.cpp
  report/report.cpp
  report/sections.cpp
  run.cpp
  search/dca_search.cpp
  search/budget.cpp
  search/judge.cpp
  search/ledger.cpp
  search/phase1.cpp
  search/phase2.cpp
  search/propose.cpp
  serve/api.cpp
  serve/assets.cpp
  serve/catalog.cpp
  serve/pages.cpp
  serve/server.cpp
  serve/snapshot.cpp
  store/run_lock.cpp
  store/run_store.cpp
  tournament/format.cpp
  tournament/nash.cpp
  tournament/results.cpp
  tournament/tournament.cpp
)
target_link_libraries(dca_master_lib PUBLIC dca_common SQLite::SQLite3 CLI11::CLI11 GLPK::GLPK
                                             PkgConfig::HTTPLIB)

add_executable(dca-master main.cpp)
target_link_libraries(dca-master PRIVATE dca_master_lib)
