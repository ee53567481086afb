#include "master/search/ledger.h"

#include <stdexcept>

namespace dca {

const TestRecord* TestLedger::Latest(const DesignPoint& design) const {
  auto it = latest_.find(design);
  return it == latest_.end() ? nullptr : &it->second;
}

TestRecord TestLedger::Evaluate(int phase, const DesignPoint& design, int games, std::string note) {
  TestRecord record;
  record.index = next_index_;
  record.phase = phase;
  record.design = design;
  record.note = std::move(note);
  record.fitness = evaluator_.Evaluate({record.index, design, games, phase});
  return record;
}

void TestLedger::Publish(const TestRecord& record) {
  if (record.index != next_index_) {
    throw std::logic_error("TestLedger: test " + std::to_string(record.index) +
                           " published out of order, expected " + std::to_string(next_index_));
  }
  latest_.insert_or_assign(record.design, record);
  ++next_index_;
  observer_.OnTest(record);
}

}  // namespace dca
