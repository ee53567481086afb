#include "master/cli/report_command.h"

#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "master/cli/usage.h"
#include "master/report/report.h"
#include "master/store/run_store.h"

namespace dca {

namespace {

// Refuses an --out that could never be written or would destroy something, before the
// database is even opened: writing over the run database itself, or into a directory that
// is not there.
void CheckOut(const std::filesystem::path& db, const std::filesystem::path& out) {
  std::error_code ec;
  if (std::filesystem::is_directory(out, ec)) {
    throw UsageError("--out " + out.string() + ": is a directory; give a file name such as " +
                     (out / "report.html").string());
  }
  if (std::filesystem::exists(out, ec) && std::filesystem::equivalent(db, out, ec)) {
    throw UsageError("--out " + out.string() + ": is the run database itself");
  }
  const std::filesystem::path parent = out.parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
    throw UsageError("--out " + out.string() + ": directory " + parent.string() +
                     " does not exist");
  }
}

int Report(const std::string& db_file, const std::string& out_file) {
  try {
    CheckOut(db_file, out_file);
  } catch (const UsageError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  }
  try {
    const RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadOnly);
    const std::string page = RenderReport(store, ReportOptions{});
    WriteFileAtomically(out_file, page);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  }
  std::cout << "wrote " << out_file << "\n";
  return 0;
}

}  // namespace

void AddReportCommand(CLI::App& app, std::function<int()>& action) {
  // The option values must outlive this function: the callback and the action run later.
  auto db_file = std::make_shared<std::string>();
  auto out_file = std::make_shared<std::string>();
  CLI::App* report = app.add_subcommand(
      "report", "write a self-contained HTML page about a run (tests, plot, constraint graph)");
  report->add_option("--db", *db_file, "run database (opened read-only)")->required();
  report->add_option("--out", *out_file, "HTML file to write (replaced atomically)")->required();
  report->callback([&action, db_file, out_file] {
    action = [db_file, out_file] { return Report(*db_file, *out_file); };
  });
}

}  // namespace dca
