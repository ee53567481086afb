#include "bench/support.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace dca::bench {

double Seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

ProcSample SampleProcess(pid_t pid) {
  ProcSample sample;
  const std::string base = "/proc/" + std::to_string(pid);
  const std::string stat = testing::ReadFile(base + "/stat");
  // Fields after the command name, which is in parentheses and may hold spaces.
  const size_t close = stat.rfind(')');
  if (close == std::string::npos) {
    return sample;
  }
  std::istringstream fields(stat.substr(close + 2));
  std::string field;
  long ticks = 0;
  for (int i = 3; fields >> field; ++i) {
    if (i == 14 || i == 15) {  // utime, stime
      ticks += std::stol(field);
    }
    if (i == 15) {
      break;
    }
  }
  sample.cpu_seconds = static_cast<double>(ticks) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::istringstream status(testing::ReadFile(base + "/status"));
  for (std::string line; std::getline(status, line);) {
    if (line.starts_with("VmRSS:")) {
      sample.rss_kib = std::stoll(line.substr(6));
    }
  }
  return sample;
}

double RunQueueWaitSeconds(pid_t pid) {
  double total = 0;
  std::error_code error;
  const std::filesystem::path tasks = "/proc/" + std::to_string(pid) + "/task";
  for (const auto& task : std::filesystem::directory_iterator(tasks, error)) {
    std::istringstream fields(testing::ReadFile((task.path() / "schedstat").string()));
    long long run = 0, wait = 0;
    if (fields >> run >> wait) {
      total += static_cast<double>(wait) * 1e-9;
    }
  }
  return total;
}

double SelfCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) * 1e-6;
}

int64_t SelfMaxRssKib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) {
    return 0;
  }
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::clamp<size_t>(rank, 1, values.size()) - 1];
}

nlohmann::json MachineFacts() {
  std::string model;
  std::istringstream cpuinfo(testing::ReadFile("/proc/cpuinfo"));
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.starts_with("model name")) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  std::string load = testing::ReadFile("/proc/loadavg");
  load = load.substr(0, load.find(' ', load.find(' ', load.find(' ') + 1) + 1));
  return {{"nproc", std::thread::hardware_concurrency()}, {"load_average", load}, {"cpu", model}};
}

void Table::Add(std::vector<std::string> row) {
  if (row.size() != columns_.size()) {
    throw std::logic_error("a table row of " + std::to_string(row.size()) + " cells for " +
                           std::to_string(columns_.size()) + " columns");
  }
  rows_.push_back(std::move(row));
}

std::string Table::Text() const {
  std::vector<size_t> width(columns_.size());
  for (size_t c = 0; c < columns_.size(); ++c) {
    width[c] = columns_[c].size();
    for (const auto& row : rows_) {
      width[c] = std::max(width[c], row[c].size());
    }
  }
  std::ostringstream out;
  auto line = [&](const std::vector<std::string>& cells) {
    for (size_t c = 0; c < cells.size(); ++c) {
      // The first column (a name) is left-aligned, figures right-aligned.
      const std::string pad(width[c] - cells[c].size(), ' ');
      out << (c == 0 ? cells[c] + pad : pad + cells[c]) << (c + 1 < cells.size() ? "  " : "\n");
    }
  };
  line(columns_);
  std::vector<std::string> rule;
  for (size_t w : width) {
    rule.push_back(std::string(w, '-'));
  }
  line(rule);
  for (const auto& row : rows_) {
    line(row);
  }
  return out.str();
}

std::string Table::Csv() const {
  auto quote = [](const std::string& cell) {
    if (cell.find_first_of(",\"\n") == std::string::npos) {
      return cell;
    }
    std::string q = "\"";
    for (char ch : cell) {
      q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    }
    return q + "\"";
  };
  std::ostringstream out;
  for (const auto* row : {&columns_}) {
    for (size_t c = 0; c < row->size(); ++c) {
      out << quote((*row)[c]) << (c + 1 < row->size() ? "," : "\n");
    }
  }
  for (const auto& row : rows_) {
    for (size_t c = 0; c < row.size(); ++c) {
      out << quote(row[c]) << (c + 1 < row.size() ? "," : "\n");
    }
  }
  return out.str();
}

nlohmann::json Table::Json() const {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : rows_) {
    nlohmann::json object;
    for (size_t c = 0; c < row.size(); ++c) {
      object[columns_[c]] = row[c];
    }
    rows.push_back(object);
  }
  return rows;
}

std::string Fixed(double value, int decimals) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(decimals);
  out << value;
  return out.str();
}

void WriteIfAsked(const std::string& path, const std::string& text) {
  if (!path.empty()) {
    testing::WriteFile(path, text);
  }
}

void WriteJsonIfAsked(const std::string& path, const nlohmann::json& json) {
  WriteIfAsked(path, json.dump(2) + "\n");
}

int GuardedMain(int (*run)(int, char**), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}

void OnThreads(int threads, const std::function<void()>& work) {
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) {
    pool.emplace_back(work);
  }
  work();
  for (std::thread& t : pool) {
    t.join();
  }
}

}  // namespace dca::bench
