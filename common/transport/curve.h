// ZeroMQ CURVE security for the master-worker link: key files, socket set-up, and the ZAP
// handler that admits only allow-listed worker keys. Without a running ZAP handler a CURVE
// server admits every client, so the master starts ZapHandler before it binds and stops if it
// fails.
#pragma once

#include <atomic>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <zmq.hpp>

namespace dca::transport {

// Z85-encoded keys, 40 characters each.
struct KeyPair {
  std::string public_key;
  std::string secret_key;
};

KeyPair GenerateKeyPair();

// Writes DIR/master.public, DIR/master.secret, DIR/worker.public, DIR/worker.secret (0600) and
// DIR/authorized_workers listing the worker public key: one key shared by every worker.
// DIR is created with mode 0700 if missing. Refuses (std::runtime_error) to overwrite keys.
void GenerateKeyDirectory(const std::filesystem::path& dir);

// A key pair of its own for the worker (or node) `name`: DIR/NAME/ holds worker.public,
// worker.secret and a copy of master.public (the directory to give that worker's --keys), and
// the line "NAME KEY" is appended to DIR/authorized_workers. Makes the master's keys first if
// DIR has none. Refuses a name that is not 1 to 64 of [A-Za-z0-9._-], or is listed already,
// and never overwrites a file. Returns DIR/NAME.
std::filesystem::path AddWorkerKey(const std::filesystem::path& dir, const std::string& name);

// The allow-list: every admitted worker public key (Z85) and its name, empty for a key listed
// without one (a key shared by several workers, which then go by the names they give).
using AuthorizedWorkers = std::map<std::string, std::string>;

// DIR/authorized_workers: one key per line, "KEY" or "NAME KEY", each optionally followed by a
// comment ("# lab-pc-3"); a line starting with '#' is a comment. Throws std::runtime_error
// naming the file and line on anything else, a key listed twice, an empty list, or a file
// others may write.
AuthorizedWorkers LoadAuthorizedWorkers(const std::filesystem::path& file);

// The master's side: its key pair and the allow-list. Throws std::runtime_error naming the
// file on a missing, unreadable, malformed or too-permissive (group/other readable) secret.
struct ServerKeys {
  KeyPair master;
  std::filesystem::path authorized_workers_file;
  AuthorizedWorkers authorized_workers;
};
ServerKeys LoadServerKeys(const std::filesystem::path& dir);

// The keys of an allow-list, what the ZAP handler admits.
std::set<std::string> KeysOf(const AuthorizedWorkers& workers);

// The worker's side: its key pair and the master's public key.
struct ClientKeys {
  KeyPair worker;
  std::string master_public_key;
};
ClientKeys LoadClientKeys(const std::filesystem::path& dir);

// Socket options; call before bind / connect.
void MakeCurveServer(zmq::socket_t& socket, const KeyPair& master);
void MakeCurveClient(zmq::socket_t& socket, const ClientKeys& keys);

// Answers ZAP requests (RFC 27) on inproc://zeromq.zap.01 of `context` in its own thread:
// CURVE clients whose key is on the allow-list get 200, everyone else 400. Start() binds the
// handler socket and throws if that fails (e.g. another handler is bound).
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& context, std::set<std::string> authorized_z85_keys);
  ~ZapHandler();  // stops the thread
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;

  void Start();
  // Admits exactly these keys from now on (a reloaded allow-list); safe from any thread.
  void SetAuthorized(std::set<std::string> authorized_z85_keys);
  // False once the handler thread has died; the master must then stop.
  bool healthy() const { return healthy_.load(); }
  // Requests answered so far, and how many were refused.
  int64_t requests() const { return requests_.load(); }
  int64_t refused() const { return refused_.load(); }

 private:
  void Serve(zmq::socket_t socket);

  zmq::context_t& context_;
  std::mutex mutex_;  // guards authorized_
  std::set<std::string> authorized_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> healthy_{true};
  std::atomic<int64_t> requests_{0};
  std::atomic<int64_t> refused_{0};
};

// True for endpoints only this machine can reach: tcp on 127.0.0.0/8, localhost or [::1],
// ipc:// and inproc://.
bool IsLocalEndpoint(const std::string& endpoint);

// True for endpoints only this user can reach without keys: an ipc:// path (the kernel checks
// the directories' and the socket file's permissions on connect; the master makes both
// private) and inproc:// (this process). Not TCP: every user of a machine reaches its
// loopback. Not an abstract ipc name (ipc://@name), which has no permissions at all. Binding
// anything else without keys needs --insecure.
bool IsPrivateEndpoint(const std::string& endpoint);

}  // namespace dca::transport
