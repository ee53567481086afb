#include "worker/runners/server_output.h"

#include <regex>

namespace dca::worker {

namespace {

constexpr size_t kTailLines = 40;

std::string Trim(std::string_view line) {
  const size_t first = line.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) {
    return "";
  }
  const size_t last = line.find_last_not_of(" \t\r\n");
  return std::string(line.substr(first, last - first + 1));
}

// rcssserver's own spelling (stadium.cpp, player.cpp, stdoutsaver.cpp, rcss/conf).
const std::regex kConnected(R"(^A new \(v\d+\) player \((\S+) (\d{1,3})\) connected\.$)");
const std::regex kDisconnected(R"(^A player disconnected : \((\S+) (\d{1,3})\)$)");
const std::regex kNames(R"(^(null|'([^']*)') vs (null|'([^']*)')$)");
const std::regex kScore(R"(^Score: (\d{1,6}) - (\d{1,6})$)");
const std::regex kPenalties(R"(^Penalties: (\d{1,6}) \(\d{1,6}\) - (\d{1,6}) \(\d{1,6}\)$)");

std::optional<std::string> TeamOrNull(const std::ssub_match& whole, const std::ssub_match& name) {
  if (whole.str() == "null") {
    return std::nullopt;
  }
  return name.str();
}

}  // namespace

void ServerOutput::Feed(std::string_view raw) {
  const std::string line = Trim(raw);
  if (line.empty()) {
    return;
  }
  tail_.push_back(line);
  if (tail_.size() > kTailLines) {
    tail_.erase(tail_.begin());
  }
  std::smatch m;
  if (std::regex_match(line, m, kConnected)) {
    const std::string team = m[1].str();
    if (!players_.contains(team)) {
      teams_.push_back(team);
    }
    players_[team].insert(std::stoi(m[2].str()));
  } else if (std::regex_match(line, m, kDisconnected)) {
    if (!ended_ && !lost_player_) {
      lost_player_ = m[1].str() + " " + m[2].str();
    }
  } else if (line == "Waiting after end of match") {
    ended_ = true;
  } else if (line == "Game Results:") {
    in_result_block_ = true;
  } else if (line.find(": error: ") != std::string::npos) {
    parameter_errors_.push_back(line);
  } else if (line.starts_with("Error initializing sockets:") &&
             line.find("Address already in use") != std::string::npos) {
    ports_in_use_ = true;
  } else if (line == "Waiting too long for clients! Exiting") {
    gave_up_on_clients_ = true;
  } else if (in_result_block_) {
    FeedResultBlock(line);
  }
}

void ServerOutput::FeedResultBlock(const std::string& line) {
  std::smatch m;
  if (std::regex_match(line, m, kNames)) {
    result_names_.emplace(TeamOrNull(m[1], m[2]), TeamOrNull(m[3], m[4]));
  } else if (std::regex_match(line, m, kScore) && result_names_) {
    ServerResult result;
    result.left = result_names_->first;
    result.right = result_names_->second;
    result.left_score = std::stoi(m[1].str());
    result.right_score = std::stoi(m[2].str());
    result_ = result;
  } else if (std::regex_match(line, m, kPenalties) && result_) {
    result_->penalties.emplace(std::stoi(m[1].str()), std::stoi(m[2].str()));
  }
}

int ServerOutput::players(const std::string& team) const {
  const auto it = players_.find(team);
  return it == players_.end() ? 0 : static_cast<int>(it->second.size());
}

std::string ServerOutput::Tail(size_t lines) const {
  std::string out;
  const size_t first = tail_.size() > lines ? tail_.size() - lines : 0;
  for (size_t i = first; i < tail_.size(); ++i) {
    out += (out.empty() ? "" : " | ") + tail_[i];
  }
  return out;
}

}  // namespace dca::worker
