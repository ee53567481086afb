// The link of a master and the workers of its own machine when no --bind is given: a ZeroMQ
// ipc socket in a fresh directory that only this user can enter (mode 0700). The kernel then
// refuses every other user's connect(), whatever path they find; TCP, loopback included, would
// let every user of the machine in.
#pragma once

#include <filesystem>
#include <string>

namespace dca {

class PrivateSocketDirectory {
 public:
  // Makes $TMPDIR/dca-XXXXXX (/tmp when that path is too long for a socket address) with mode
  // 0700. Throws std::runtime_error naming the directory when it cannot.
  PrivateSocketDirectory();
  ~PrivateSocketDirectory();  // removes the directory and what is in it
  PrivateSocketDirectory(const PrivateSocketDirectory&) = delete;
  PrivateSocketDirectory& operator=(const PrivateSocketDirectory&) = delete;

  // "ipc://DIR/broker": what the broker binds and the local workers connect to.
  std::string endpoint() const { return "ipc://" + (directory_ / "broker").string(); }

 private:
  std::filesystem::path directory_;
};

}  // namespace dca
