// The `export` query: every table of a run database as CSV with a header line, and the
// stored effective config as JSON, for pandas, R or a spreadsheet. docs/queries.md lists the
// columns.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "master/store/run_store.h"

namespace dca {

// The export would replace files that exist and overwriting was not asked for. Nothing was
// written.
class ExistingFilesError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ExportedFile {
  std::string name;  // "tests.csv", ..., "config.json"
  int64_t rows = 0;  // data rows of a CSV file; for config.json 1, or 0 without a config
};

// The files an export writes, in the order it writes them.
std::vector<std::string> ExportFileNames();

// Writes ExportFileNames() into `dir` (created if missing) from one snapshot of the store, so
// the files agree with each other even while the master writes. CSV values are exactly as
// stored: integers, REALs in shortest round-trip form, text quoted per RFC 4180, NULL as an
// empty field. config.json is the stored config ("null" before there is one).
// Throws ExistingFilesError, before writing anything, if one of the files exists and
// `overwrite` is false. Every file is written under a temporary name in `dir` and all are
// renamed into place only once all are complete, so a failed export (a full disk, a store
// error) leaves no new file, and never a half-written one.
std::vector<ExportedFile> ExportRun(const RunStore& store, const std::filesystem::path& dir,
                                    bool overwrite);

}  // namespace dca
