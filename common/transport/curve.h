// ZeroMQ CURVE security for the master-worker link: key files, socket set-up, and the ZAP
// handler that admits only allow-listed worker keys. Without a running ZAP handler a CURVE
// server admits every client, so the master starts ZapHandler before it binds and stops if it
// fails.
#pragma once

#include <atomic>
#include <filesystem>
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
// DIR/authorized_workers (the worker public key, one key per line; '#' starts a comment).
// DIR is created with mode 0700 if missing. Refuses (std::runtime_error) to overwrite keys.
void GenerateKeyDirectory(const std::filesystem::path& dir);

// The master's side: its key pair and the allow-list. Throws std::runtime_error naming the
// file on a missing, unreadable, malformed or too-permissive (group/other readable) secret.
struct ServerKeys {
  KeyPair master;
  std::set<std::string> authorized_workers;
};
ServerKeys LoadServerKeys(const std::filesystem::path& dir);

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
  // False once the handler thread has died; the master must then stop.
  bool healthy() const { return healthy_.load(); }
  // Requests answered so far, and how many were refused.
  int64_t requests() const { return requests_.load(); }
  int64_t refused() const { return refused_.load(); }

 private:
  void Serve(zmq::socket_t socket);

  zmq::context_t& context_;
  std::set<std::string> authorized_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> healthy_{true};
  std::atomic<int64_t> requests_{0};
  std::atomic<int64_t> refused_{0};
};

// True for endpoints only this machine can reach: tcp on 127.0.0.0/8, localhost or [::1],
// ipc:// and inproc://. Binding anything else without keys needs --insecure.
bool IsLocalEndpoint(const std::string& endpoint);

}  // namespace dca::transport
