// The poison rule of docs/protocol.md: a job is failed as poison only when more distinct workers
// died holding it than the run's own rate of deaths explains.
#include "master/broker/poison.h"

#include <cmath>

#include <gtest/gtest.h>

namespace dca {
namespace {

// A job whose every lease so far was lost, each on its own worker.
JobRecord LostOn(int workers) {
  JobRecord job;
  for (int w = 0; w < workers; ++w) {
    job.losses.push_back({"w" + std::to_string(w), "w" + std::to_string(w) + "#1"});
  }
  job.leases_after_first_loss = workers - 1;
  return job;
}

TEST(Poison, BinomialTailMatchesItsClosedForms) {
  EXPECT_DOUBLE_EQ(BinomialTail(5, 0, 0.3), 1.0);
  EXPECT_NEAR(BinomialTail(3, 3, 0.1), 1e-3, 1e-15);
  EXPECT_NEAR(BinomialTail(4, 1, 0.5), 1.0 - 1.0 / 16.0, 1e-12);
  EXPECT_NEAR(
      BinomialTail(10, 2, 0.2),
      1.0 - 0.8 * 0.8 * 0.8 * 0.8 * 0.8 * 0.8 * 0.8 * 0.8 * 0.8 * 0.8 - 10 * 0.2 * std::pow(0.8, 9),
      1e-12);
  EXPECT_EQ(BinomialTail(2, 3, 0.9), 0.0);
}

// A calm run: a few deaths in ten thousand leases. A job that killed three workers in a row
// cannot be chance.
TEST(Poison, AJobThatKilledThreeWorkersOfACalmRunIsPoison) {
  LeaseLosses run;
  run.leases = 10000;
  run.lost = 4;        // the job's three and one other game's
  run.re_leases = 12;  // the job's two and ten re-leases of the games lost beside it, all fine
  run.re_lost = 2;
  run.re_lost_by_death = {{"w1#1", 1}, {"w2#1", 1}};
  run.jobs_lost = 2;
  const PoisonVerdict verdict = JudgePoison(run, LostOn(3));
  EXPECT_TRUE(verdict.poison) << verdict.Describe();
  EXPECT_EQ(verdict.workers, 3);
  EXPECT_LT(verdict.chance, kPoisonFalseAlarm);
  EXPECT_NE(verdict.Describe().find("poison: 3 distinct workers"), std::string::npos);
  EXPECT_FALSE(JudgePoison(run, LostOn(2)).poison) << "two workers are never enough";
}

// The same losses on a cluster where a third of the re-leased games' workers die (the chaos of
// a preempted partition): chance explains them.
TEST(Poison, TheSameLossesUnderChaosAreChance) {
  LeaseLosses run;
  run.leases = 100000;
  run.lost = 3000;
  run.re_leases = 2000;
  run.re_lost = 600;
  run.jobs_lost = 1500;
  for (int workers : {3, 5, 8}) {
    const PoisonVerdict verdict = JudgePoison(run, LostOn(workers));
    EXPECT_FALSE(verdict.poison) << workers << ": " << verdict.Describe();
    EXPECT_GT(verdict.death_rate, 0.3) << "an upper bound on the rate";
  }
  EXPECT_TRUE(JudgePoison(run, LostOn(25)).poison) << "but not without end";
}

// Games lost in the job's own deaths died of the job, if it is poison: they are no evidence
// that the run's workers die often.
TEST(Poison, GamesLostBesideTheJobDoNotRaiseTheRate) {
  LeaseLosses run;
  run.leases = 100000;
  run.lost = 12;
  run.re_leases = 20;
  run.re_lost = 8;  // the job's two, and six of its neighbours in the same deaths
  run.re_lost_by_death = {{"w1#1", 4}, {"w2#1", 4}};
  run.jobs_lost = 4;
  EXPECT_TRUE(JudgePoison(run, LostOn(3)).poison) << JudgePoison(run, LostOn(3)).Describe();
  run.re_lost_by_death = {{"elsewhere#1", 8}};  // the same losses in other deaths
  EXPECT_FALSE(JudgePoison(run, LostOn(3)).poison) << JudgePoison(run, LostOn(3)).Describe();
}

}  // namespace
}  // namespace dca
