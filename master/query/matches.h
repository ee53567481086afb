// The `matches` query: one line per game (job) of a run, with its outcome and its last
// failure. Jobs are streamed, never all held, so it serves runs of millions of games.
#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "master/query/formats.h"
#include "master/query/text.h"
#include "master/store/run_store.h"

namespace dca {

// table, csv, json, markdown.
std::vector<Format> MatchFormats();

// Calls its argument for every job to print, in order. WriteMatches may call it twice (a
// table measures its columns first), so it must yield the same jobs each time: read them
// inside RunStore::ReadConsistently.
using JobSource = std::function<void(const std::function<void(const JobRecord&)>&)>;

// Writes the jobs of `source`; `opponents` names the opponent indices (an index without a
// name prints as "#i").
//   csv       job,test,opponent,game,seed,side,worker,attempts,status,goals_for,goals_against,
//             goal_diff,duration_s,finished_at,failure,failure_detail: values exactly as
//             stored, empty when absent (goals, duration and finished_at unless done; worker
//             unless done; failure unless an attempt ended without a result)
//   json      an array of objects with the csv keys, null for absent values
//   table     the same with goals as "for against diff", duration to 0.1 s, finished_at to the
//             second and the failure as one "kind: detail" reason
//   markdown  the table's columns as a Markdown table
// Throws std::invalid_argument for kDot.
void WriteMatches(const JobSource& source, const std::vector<std::string>& opponents, Format format,
                  std::ostream& out);

// The columns of the table and markdown formats, and one job's cells in them: the goals as
// "for against diff", the duration to 0.1 s, the time to the second, the failure as one reason.
const std::vector<Column>& MatchColumns();
std::vector<std::string> MatchCells(const JobRecord& job,
                                    const std::vector<std::string>& opponents);

// The opponent names of a stored config (opponents[i].name), in index order.
std::vector<std::string> OpponentNames(const nlohmann::json& config);

// "kind: detail" as a person reads it: the detail alone when it already starts with the kind
// (the broker stores "lost: worker w1 went silent"), the kind alone without a detail.
std::string FailureReason(const AttemptRecord& failure);

}  // namespace dca
