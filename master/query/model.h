// The `model` query: the fitness model (master/model/fitness_model.h) fitted to a run's stored
// games, whatever mode played them: its element x rank effects, its best design point with
// what it predicts over the start and over the run's answer, and how well it predicted each
// test before that test was played. docs/queries.md documents it.
#pragma once

#include <string>
#include <vector>

#include "master/model/fitness_model.h"
#include "master/query/formats.h"
#include "master/search/records.h"
#include "master/store/run_store.h"

namespace dca {

struct RunModel {
  std::string run;                // the run's name
  std::vector<TestRecord> tests;  // as stored
  std::vector<ModelTest> games;   // what was fitted: each test's game indices, as it counted them
  FitnessModel model;
  int answer = 0;  // the run's answer (BestOfLatestPhase)
  Estimate best_over_initial;
  Estimate best_over_answer;
  // A test's paired difference with test 0, measured, and as the model fitted to the tests
  // before it predicted it; for the tests after the first tenth of the run.
  struct Forecast {
    int test = 0;
    double measured = 0.0;
    double predicted = 0.0;
    double std_error = 0.0;  // of measured - predicted
    bool within() const;     // within two standard errors
  };
  std::vector<Forecast> forecasts;
  double ShareForecastWithin() const;
};

// table, csv, json.
std::vector<Format> ModelFormats();

// Fits the model to the stored games of every test: each test's game indices from 0 up to the
// count it pooled, each the goal difference weighted over the opponents. Throws
// std::runtime_error naming what is missing: a file with no run, a run with no stored games
// (one played --in-process keeps none). Without `forecasts`, none are made: each refits the
// model, which a page refreshed every few seconds need not pay for.
RunModel ReadRunModel(const RunStore& store, bool forecasts = true);

//   table  the fit, the effects (elements x ranks, with standard errors), the best design point
//          and the forecasts' summary
//   csv    element,rank,effect,std_error: one line per element and rank
//   json   {"run", "tests", "games", "residual_sd", "share_within_two_errors",
//           "effects": [{"element","rank","effect","std_error"}], "best": {"design",
//           "over_initial": {"mean","std_error"}, "over_answer": {...}, "answer_test"},
//           "forecasts": [{"test","measured","predicted","std_error","within"}],
//           "share_forecast_within"}
std::string FormatRunModel(const RunModel& model, Format format);

}  // namespace dca
