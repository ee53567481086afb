# The master's rooms, from the bottom up. Each may include only the rooms it lists
# (docs/architecture.md; tests/unit/rooms_test.cpp holds every include to it).

# What the search decides (tests, constraints), as the store keeps and the queries read it.
dca_room(dca_records INTERFACE FILES search/records.h ROOMS dca_common)

# The one interface the search plays games through.
dca_room(dca_evaluator INTERFACE FILES evaluation/evaluator.h ROOMS dca_common)

# A model of the fitness over all design points, fitted to every game of a run's tests.
dca_room(dca_model FILES model/fitness_model.cpp model/symmetric_matrix.cpp ROOMS dca_common)

# Nash averaging of a meta-game (GLPK's linear programs), and the dynamic weights built on it.
dca_room(dca_nash FILES tournament/dynamic_nash.cpp tournament/nash.cpp LIBRARIES GLPK::GLPK)
target_include_directories(dca_nash PUBLIC ${PROJECT_SOURCE_DIR})  # it needs no room for them

# The DCA search as the paper writes it: it plays through an Evaluator and knows no broker
# and no store.
dca_room(dca_search
  FILES
    search/budget.cpp
    search/dca_search.cpp
    search/judge.cpp
    search/ledger.cpp
    search/model_race.cpp
    search/phase1.cpp
    search/phase2.cpp
    search/propose.cpp
  ROOMS dca_common dca_evaluator dca_records dca_model dca_nash
)

# The SQLite run database.
dca_room(dca_store
  FILES
    store/run_lock.cpp
    store/run_store.cpp
    store/store_jobs.cpp
    store/store_records.cpp
    store/store_schema.cpp
    store/store_summaries.cpp
    store/store_support.cpp
  ROOMS dca_common dca_records
  LIBRARIES SQLite::SQLite3
)

# Workers whose games stand out from the others' (read by the broker and by the queries).
dca_room(dca_outliers FILES broker/outliers.cpp ROOMS dca_store)

# The ZeroMQ ROUTER the workers connect to.
dca_room(dca_broker
  FILES
    broker/broker.cpp
    broker/broker_internal.h
    broker/broker_messages.cpp
    broker/broker_speculation.cpp
    broker/broker_workers.cpp
    broker/poison.cpp
  ROOMS dca_common dca_store dca_outliers)

# The Evaluator's implementations, and the sharding of a test into games they all use.
dca_room(dca_evaluation
  FILES
    evaluation/distributed_evaluator.cpp
    evaluation/local_evaluator.cpp
    evaluation/sharding.cpp
    evaluation/table_evaluator.cpp
  ROOMS dca_common dca_evaluator dca_broker dca_store
)

# Reading a run: the query commands, the HTML report, a round robin's results.
dca_room(dca_query
  FILES
    query/export.cpp
    query/formats.cpp
    query/matches.cpp
    query/model.cpp
    query/status.cpp
    query/text.cpp
    query/workers.cpp
  ROOMS dca_common dca_records dca_store dca_outliers dca_model
)
dca_room(dca_report
  FILES
    report/graphviz.cpp
    report/html.cpp
    report/opponents.cpp
    report/plot.cpp
    report/report.cpp
    report/sections.cpp
  ROOMS dca_common dca_records dca_store dca_query
)
dca_room(dca_tournament
  FILES
    tournament/format.cpp
    tournament/results.cpp
  ROOMS dca_common dca_store dca_query dca_nash
)

# What a run puts together: the store, the broker, local workers and the search.
dca_room(dca_runs
  FILES
    local_workers.cpp
    private_link.cpp
    run.cpp
    workers.cpp
  ROOMS dca_common dca_records dca_search dca_evaluation dca_broker dca_store dca_query
        dca_process
)

# `evaluate` and `tournament`: fixed plans of games without a search.
dca_room(dca_batch
  FILES
    batch/evaluate.cpp
    batch/plan.cpp
    batch/table.cpp
    batch/tournament.cpp
  ROOMS dca_common dca_runs dca_evaluation dca_store dca_query dca_tournament
)

# `dca-master serve`: the live dashboard, read only.
dca_room(dca_serve
  FILES
    serve/access.cpp
    serve/api.cpp
    serve/assets.cpp
    serve/catalog.cpp
    serve/pages.cpp
    serve/server.cpp
    serve/snapshot.cpp
  ROOMS dca_common dca_store dca_query dca_report dca_tournament
  LIBRARIES PkgConfig::HTTPLIB
)

# The commands: everything of the master but main(), so tests link the code the binary runs.
dca_room(dca_master_lib
  FILES
    cli/batch_commands.cpp
    cli/commands.cpp
    cli/query_commands.cpp
    cli/report_command.cpp
    cli/serve_command.cpp
    cli/usage.h
  ROOMS dca_common dca_store dca_query dca_report dca_tournament dca_runs dca_batch dca_serve
  LIBRARIES CLI11::CLI11
)

dca_room(dca-master EXECUTABLE FILES main.cpp ROOMS dca_master_lib)
