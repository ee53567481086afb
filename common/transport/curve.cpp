#include "common/transport/curve.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <spdlog/spdlog.h>
#include <zmq_addon.hpp>

namespace dca::transport {

namespace {

namespace fs = std::filesystem;

constexpr size_t kZ85KeyLength = 40;
constexpr size_t kBinaryKeyLength = 32;

constexpr char kZapEndpoint[] = "inproc://zeromq.zap.01";
// Setting a ZAP domain on the server makes libzmq consult the handler for every handshake.
constexpr char kZapDomain[] = "dca";
// Short enough that the destructor returns promptly, long enough that the thread idles.
constexpr std::chrono::milliseconds kZapPollInterval{100};
// Refused keys are logged once each, since a refused client reconnects every few hundred ms;
// the bound keeps a flood of random keys from growing the set without limit.
constexpr size_t kMaxRememberedRefusals = 1024;

constexpr char kMasterPublic[] = "master.public";
constexpr char kMasterSecret[] = "master.secret";
constexpr char kWorkerPublic[] = "worker.public";
constexpr char kWorkerSecret[] = "worker.secret";
constexpr char kAuthorizedWorkers[] = "authorized_workers";

std::string_view Trim(std::string_view text) {
  constexpr std::string_view kSpace = " \t\r\n\f\v";
  const size_t begin = text.find_first_not_of(kSpace);
  if (begin == std::string_view::npos) {
    return {};
  }
  const size_t end = text.find_last_not_of(kSpace);
  return text.substr(begin, end - begin + 1);
}

bool IsZ85Key(std::string_view text) {
  if (text.size() != kZ85KeyLength) {
    return false;
  }
  const std::string terminated(text);  // zmq_z85_decode reads a NUL-terminated string
  uint8_t binary[kBinaryKeyLength];
  return zmq_z85_decode(binary, terminated.c_str()) != nullptr;
}

std::string OctalMode(fs::perms perms) {
  std::ostringstream out;
  out << '0' << std::oct << (static_cast<unsigned>(perms) & 0777u);
  return out.str();
}

std::string ErrnoText() {
  return std::strerror(errno);
}

// Owns a file descriptor so every error path below closes it.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor() {
    if (fd_ >= 0) {
      ::close(fd_);
    }
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;

  int get() const { return fd_; }
  // Closes now, so that a failing close (e.g. a full disk) is reported.
  int Close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc;
  }

 private:
  int fd_;
};

// Creates `path` with mode 0600; fails if it exists (O_EXCL), so a key is never overwritten,
// and does not follow a symlink planted in its place.
void WriteNewPrivateFile(const fs::path& path, const std::string& contents) {
  FileDescriptor fd(
      ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600));
  if (fd.get() < 0) {
    throw std::runtime_error(path.string() + ": cannot create: " + ErrnoText());
  }
  // The umask may have taken bits away; the mode must be exactly 0600 either way.
  if (::fchmod(fd.get(), 0600) != 0) {
    throw std::runtime_error(path.string() + ": cannot chmod 600: " + ErrnoText());
  }
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd.get(), contents.data() + written, contents.size() - written);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n < 0) {
      throw std::runtime_error(path.string() + ": cannot write: " + ErrnoText());
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd.get()) != 0 || fd.Close() != 0) {
    throw std::runtime_error(path.string() + ": cannot write: " + ErrnoText());
  }
}

void CreatePrivateDirectory(const fs::path& dir) {
  std::error_code error;
  const fs::file_status status = fs::status(dir, error);
  if (fs::exists(status)) {
    if (!fs::is_directory(status)) {
      throw std::runtime_error(dir.string() + ": exists and is not a directory");
    }
    return;
  }
  if (dir.has_parent_path()) {
    fs::create_directories(dir.parent_path(), error);
    if (error) {
      throw std::runtime_error(dir.parent_path().string() + ": cannot create: " + error.message());
    }
  }
  if (::mkdir(dir.c_str(), 0700) != 0 || ::chmod(dir.c_str(), 0700) != 0) {
    throw std::runtime_error(dir.string() + ": cannot create directory: " + ErrnoText());
  }
}

// The file's whole text, after checking it is a regular file. `secret` files must not be
// accessible to group or others: a leaked master or worker secret lets anyone impersonate it.
std::string ReadSmallFile(const fs::path& path, bool secret) {
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  if (error || !fs::exists(status)) {
    throw std::runtime_error(path.string() + ": cannot read: " +
                             (error ? error.message() : std::string("no such file")));
  }
  if (!fs::is_regular_file(status)) {
    throw std::runtime_error(path.string() + ": not a regular file");
  }
  if (secret &&
      (status.permissions() & (fs::perms::group_all | fs::perms::others_all)) != fs::perms::none) {
    throw std::runtime_error(path.string() +
                             ": secret key is accessible by group or others (mode " +
                             OctalMode(status.permissions()) + "); run chmod 600 " + path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) {
    throw std::runtime_error(path.string() + ": cannot open: " + ErrnoText());
  }
  std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) {
    throw std::runtime_error(path.string() + ": cannot read: " + ErrnoText());
  }
  return text;
}

std::string ReadKeyFile(const fs::path& path, bool secret) {
  const std::string text = ReadSmallFile(path, secret);
  const std::string_view key = Trim(text);
  if (!IsZ85Key(key)) {
    throw std::runtime_error(path.string() +
                             ": expected one Z85-encoded CURVE key (40 characters) on one line");
  }
  return std::string(key);
}

// Reads NAME.public and NAME.secret and checks they belong together, so that a key copied
// from the wrong machine fails here rather than as a silent handshake failure later.
KeyPair ReadKeyPair(const fs::path& dir, const char* public_name, const char* secret_name) {
  KeyPair pair;
  pair.public_key = ReadKeyFile(dir / public_name, /*secret=*/false);
  pair.secret_key = ReadKeyFile(dir / secret_name, /*secret=*/true);
  char derived[kZ85KeyLength + 1];
  if (zmq_curve_public(derived, pair.secret_key.c_str()) != 0 || pair.public_key != derived) {
    throw std::runtime_error((dir / public_name).string() + ": is not the public key of " +
                             (dir / secret_name).string());
  }
  return pair;
}

constexpr size_t kMaxWorkerName = 64;

bool IsWorkerName(std::string_view name) {
  return !name.empty() && name.size() <= kMaxWorkerName &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                  c == '.' || c == '_' || c == '-';
         });
}

// The next whitespace-separated token of `text` from `at`, moving `at` past it.
std::string_view NextToken(std::string_view text, size_t& at) {
  const size_t begin = text.find_first_not_of(" \t", at);
  if (begin == std::string_view::npos) {
    at = text.size();
    return {};
  }
  const size_t end = std::min(text.find_first_of(" \t", begin), text.size());
  at = end;
  return text.substr(begin, end - begin);
}

}  // namespace

// One key per line, "KEY" or "NAME KEY", optionally followed by a comment ("KEY  # lab-pc-3");
// a line starting with '#' is a comment. '#' is a Z85 digit, so comments are not cut at any
// '#': it is the last digit (84), and 84 * 85^4 > 2^32, so it never starts a 5-digit group and
// no key starts with it, but it does occur inside keys.
AuthorizedWorkers LoadAuthorizedWorkers(const fs::path& path) {
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  // Whoever can write the allow-list can admit their own key.
  if (fs::exists(status) && (status.permissions() & (fs::perms::group_write |
                                                     fs::perms::others_write)) != fs::perms::none) {
    throw std::runtime_error(path.string() + ": is writable by group or others (mode " +
                             OctalMode(status.permissions()) + "); run chmod 600 " + path.string());
  }
  std::istringstream in(ReadSmallFile(path, /*secret=*/false));
  AuthorizedWorkers workers;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string_view text = Trim(line);
    if (text.empty() || text.front() == '#') {
      continue;
    }
    const std::string where = path.string() + ":" + std::to_string(number);
    size_t at = 0;
    std::string_view name;
    std::string_view key = NextToken(text, at);
    size_t after_key = at;
    std::string_view next = NextToken(text, after_key);
    if (!IsZ85Key(key) && !next.empty() && next.front() != '#') {
      // "NAME KEY": a key of one worker.
      if (!IsWorkerName(key)) {
        throw std::runtime_error(where +
                                 ": expected a worker name (1 to 64 of A-Z a-z 0-9 . _ -) "
                                 "before the key, got '" +
                                 std::string(key.substr(0, 60)) + "'");
      }
      name = key;
      key = next;
      at = after_key;
    }
    if (!IsZ85Key(key)) {
      throw std::runtime_error(where +
                               ": expected a Z85-encoded CURVE public key (40 characters), got '" +
                               std::string(key.substr(0, 60)) + "'");
    }
    const std::string_view rest = Trim(text.substr(at));
    if (!rest.empty() && rest.front() != '#') {
      throw std::runtime_error(where + ": unexpected text after the key (comments start with '#')");
    }
    if (!workers.emplace(std::string(key), std::string(name)).second) {
      throw std::runtime_error(where + ": the key is listed twice; a key names one worker");
    }
  }
  if (workers.empty()) {
    throw std::runtime_error(path.string() + ": lists no worker keys, so no worker could connect");
  }
  return workers;
}

namespace {

// What the handler answers to one ZAP request.
struct ZapDecision {
  bool admitted = false;
  std::string status_text;
  std::string user_id;  // the admitted worker's Z85 key; messages carry it as "User-Id"
  std::string log_key;  // what identifies the client in the log
};

// Request frames (RFC 27): version, request id, domain, address, identity, mechanism,
// credentials...
ZapDecision Decide(const std::vector<zmq::message_t>& request,
                   const std::set<std::string>& authorized) {
  ZapDecision decision;
  if (request.size() < 6 || request[0].to_string() != "1.0") {
    decision.status_text = "malformed ZAP request";
    decision.log_key = "malformed request";
    return decision;
  }
  const std::string mechanism = request[5].to_string();
  if (mechanism != "CURVE") {
    decision.status_text = "mechanism " + mechanism + " not allowed";
    decision.log_key = "mechanism " + mechanism;
    return decision;
  }
  if (request.size() != 7 || request[6].size() != kBinaryKeyLength) {
    decision.status_text = "malformed CURVE credentials";
    decision.log_key = "malformed CURVE credentials";
    return decision;
  }
  char z85[kZ85KeyLength + 1];
  if (zmq_z85_encode(z85, static_cast<const uint8_t*>(request[6].data()), kBinaryKeyLength) ==
      nullptr) {
    decision.status_text = "malformed CURVE credentials";
    decision.log_key = "malformed CURVE credentials";
    return decision;
  }
  decision.log_key = std::string("key ") + z85;
  if (!authorized.contains(z85)) {
    decision.status_text = "key not in authorized_workers";
    return decision;
  }
  decision.admitted = true;
  decision.status_text = "OK";
  decision.user_id = z85;
  return decision;
}

}  // namespace

KeyPair GenerateKeyPair() {
  char public_key[kZ85KeyLength + 1];
  char secret_key[kZ85KeyLength + 1];
  if (zmq_curve_keypair(public_key, secret_key) != 0) {
    throw std::runtime_error(std::string("cannot generate a CURVE key pair: ") +
                             zmq_strerror(zmq_errno()) + " (is libzmq built with CURVE support?)");
  }
  return KeyPair{public_key, secret_key};
}

void GenerateKeyDirectory(const fs::path& dir) {
  // Checked up front so that an existing directory is left exactly as it was.
  for (const char* name :
       {kMasterPublic, kMasterSecret, kWorkerPublic, kWorkerSecret, kAuthorizedWorkers}) {
    std::error_code error;
    if (fs::exists(fs::symlink_status(dir / name, error))) {
      throw std::runtime_error((dir / name).string() +
                               ": exists; refusing to overwrite keys (choose another directory)");
    }
  }
  CreatePrivateDirectory(dir);
  const KeyPair master = GenerateKeyPair();
  const KeyPair worker = GenerateKeyPair();
  WriteNewPrivateFile(dir / kMasterSecret, master.secret_key + "\n");
  WriteNewPrivateFile(dir / kMasterPublic, master.public_key + "\n");
  WriteNewPrivateFile(dir / kWorkerSecret, worker.secret_key + "\n");
  WriteNewPrivateFile(dir / kWorkerPublic, worker.public_key + "\n");
  WriteNewPrivateFile(
      dir / kAuthorizedWorkers,
      "# Worker public keys the master admits, one per line.\n" + worker.public_key + "\n");
}

fs::path AddWorkerKey(const fs::path& dir, const std::string& name) {
  if (!IsWorkerName(name)) {
    throw std::runtime_error("--worker '" + name +
                             "': expected a name of 1 to 64 of A-Z a-z 0-9 . _ -");
  }
  std::error_code error;
  const bool has_master = fs::exists(dir / kMasterSecret, error);
  const fs::path worker_dir = dir / name;
  if (fs::exists(fs::symlink_status(worker_dir, error))) {
    throw std::runtime_error(worker_dir.string() +
                             ": exists; refusing to overwrite keys (choose another name)");
  }
  if (has_master) {
    for (const auto& [key, listed] : LoadAuthorizedWorkers(dir / kAuthorizedWorkers)) {
      if (listed == name) {
        throw std::runtime_error(
            (dir / kAuthorizedWorkers).string() + ": lists a worker '" + name +
            "' already; remove its line first to give it a new key, or choose another name");
      }
    }
  } else {
    for (const char* file : {kMasterPublic, kAuthorizedWorkers}) {
      if (fs::exists(fs::symlink_status(dir / file, error))) {
        throw std::runtime_error((dir / file).string() + ": exists without " +
                                 (dir / kMasterSecret).string() + "; not a key directory");
      }
    }
    CreatePrivateDirectory(dir);
    const KeyPair master = GenerateKeyPair();
    WriteNewPrivateFile(dir / kMasterSecret, master.secret_key + "\n");
    WriteNewPrivateFile(dir / kMasterPublic, master.public_key + "\n");
    WriteNewPrivateFile(dir / kAuthorizedWorkers,
                        "# Worker public keys the master admits, one per line: KEY (a key of\n"
                        "# several workers) or NAME KEY (one worker's own).\n");
  }
  const std::string master_public = ReadKeyFile(dir / kMasterPublic, /*secret=*/false);
  CreatePrivateDirectory(worker_dir);
  const KeyPair worker = GenerateKeyPair();
  WriteNewPrivateFile(worker_dir / kWorkerSecret, worker.secret_key + "\n");
  WriteNewPrivateFile(worker_dir / kWorkerPublic, worker.public_key + "\n");
  WriteNewPrivateFile(worker_dir / kMasterPublic, master_public + "\n");
  // Appended last: the worker's files are whole before the master admits the key.
  std::ofstream out(dir / kAuthorizedWorkers, std::ios::app);
  out << name << " " << worker.public_key << "\n";
  out.flush();
  if (!out) {
    throw std::runtime_error((dir / kAuthorizedWorkers).string() +
                             ": cannot append: " + ErrnoText());
  }
  return worker_dir;
}

ServerKeys LoadServerKeys(const fs::path& dir) {
  ServerKeys keys;
  keys.master = ReadKeyPair(dir, kMasterPublic, kMasterSecret);
  keys.authorized_workers_file = dir / kAuthorizedWorkers;
  keys.authorized_workers = LoadAuthorizedWorkers(keys.authorized_workers_file);
  return keys;
}

std::set<std::string> KeysOf(const AuthorizedWorkers& workers) {
  std::set<std::string> keys;
  for (const auto& [key, name] : workers) {
    keys.insert(key);
  }
  return keys;
}

ClientKeys LoadClientKeys(const fs::path& dir) {
  ClientKeys keys;
  keys.worker = ReadKeyPair(dir, kWorkerPublic, kWorkerSecret);
  keys.master_public_key = ReadKeyFile(dir / kMasterPublic, /*secret=*/false);
  return keys;
}

void MakeCurveServer(zmq::socket_t& socket, const KeyPair& master) {
  socket.set(zmq::sockopt::curve_server, true);
  socket.set(zmq::sockopt::curve_secretkey, master.secret_key);
  socket.set(zmq::sockopt::curve_publickey, master.public_key);
  socket.set(zmq::sockopt::zap_domain, kZapDomain);
}

void MakeCurveClient(zmq::socket_t& socket, const ClientKeys& keys) {
  socket.set(zmq::sockopt::curve_serverkey, keys.master_public_key);
  socket.set(zmq::sockopt::curve_publickey, keys.worker.public_key);
  socket.set(zmq::sockopt::curve_secretkey, keys.worker.secret_key);
}

ZapHandler::ZapHandler(zmq::context_t& context, std::set<std::string> authorized_z85_keys)
    : context_(context), authorized_(std::move(authorized_z85_keys)) {
  for (const std::string& key : authorized_) {
    if (!IsZ85Key(key)) {
      throw std::invalid_argument("ZAP handler: '" + key + "' is not a Z85 CURVE public key");
    }
  }
}

void ZapHandler::SetAuthorized(std::set<std::string> authorized_z85_keys) {
  std::lock_guard lock(mutex_);
  authorized_ = std::move(authorized_z85_keys);
}

ZapHandler::~ZapHandler() {
  stopping_.store(true);
  if (thread_.joinable()) {
    thread_.join();
  }
}

void ZapHandler::Start() {
  if (thread_.joinable()) {
    throw std::logic_error("ZapHandler::Start called twice");
  }
  zmq::socket_t socket(context_, zmq::socket_type::rep);
  socket.set(zmq::sockopt::linger, 0);
  try {
    socket.bind(kZapEndpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(std::string("ZAP handler: cannot bind ") + kZapEndpoint + ": " +
                             e.what() + " (is another handler running in this context?)");
  }
  thread_ = std::thread(&ZapHandler::Serve, this, std::move(socket));
}

void ZapHandler::Serve(zmq::socket_t socket) {
  try {
    std::set<std::string> logged_refusals;
    while (!stopping_.load()) {
      zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
      // zmq_poll directly: cppzmq's poll throws on EINTR, and a signal meant for the main
      // thread (SIGINT for a graceful stop) must not kill the handler.
      const int ready = zmq_poll(&item, 1, static_cast<long>(kZapPollInterval.count()));
      if (ready < 0 && zmq_errno() == EINTR) {
        continue;
      }
      if (ready < 0) {
        throw zmq::error_t();
      }
      if ((item.revents & ZMQ_POLLIN) == 0) {
        continue;
      }
      std::vector<zmq::message_t> request;
      if (!zmq::recv_multipart(socket, std::back_inserter(request), zmq::recv_flags::dontwait)) {
        continue;
      }
      ZapDecision decision;
      {
        std::lock_guard lock(mutex_);
        decision = Decide(request, authorized_);
      }
      const std::string address = request.size() > 3 ? request[3].to_string() : std::string("?");
      if (decision.admitted) {
        spdlog::debug("ZAP: admitted worker {} from {}", decision.log_key, address);
      } else if (logged_refusals.size() < kMaxRememberedRefusals &&
                 logged_refusals.insert(decision.log_key).second) {
        spdlog::warn("ZAP: refused {} from {}: {} (repeats are logged at debug level)",
                     decision.log_key, address, decision.status_text);
      } else {
        spdlog::debug("ZAP: refused {} from {}: {}", decision.log_key, address,
                      decision.status_text);
      }

      // Counted before replying, so a client that has its answer also sees it counted.
      requests_.fetch_add(1);
      if (!decision.admitted) {
        refused_.fetch_add(1);
      }

      // Reply frames: version, request id, status code, status text, user id, metadata.
      const std::string request_id = request.size() > 1 ? request[1].to_string() : std::string();
      const std::string status_code = decision.admitted ? "200" : "400";
      socket.send(zmq::buffer(std::string_view("1.0")), zmq::send_flags::sndmore);
      socket.send(zmq::buffer(request_id), zmq::send_flags::sndmore);
      socket.send(zmq::buffer(status_code), zmq::send_flags::sndmore);
      socket.send(zmq::buffer(decision.status_text), zmq::send_flags::sndmore);
      socket.send(zmq::buffer(decision.user_id), zmq::send_flags::sndmore);
      socket.send(zmq::message_t(), zmq::send_flags::none);
    }
  } catch (const std::exception& e) {
    healthy_.store(false);
    spdlog::error("ZAP handler stopped: {}; CURVE clients can no longer be authenticated",
                  e.what());
  }
}

bool IsPrivateEndpoint(const std::string& endpoint) {
  const std::string_view text(endpoint);
  return (text.starts_with("ipc://") && text.size() > 6 && !text.starts_with("ipc://@")) ||
         text.starts_with("inproc://");
}

bool IsLocalEndpoint(const std::string& endpoint) {
  const std::string_view text(endpoint);
  if (text.starts_with("ipc://") || text.starts_with("inproc://")) {
    return true;
  }
  constexpr std::string_view kTcp = "tcp://";
  if (!text.starts_with(kTcp)) {
    return false;
  }
  const std::string_view address = text.substr(kTcp.size());
  // "tcp://source;destination" and anything unusual are treated as reachable from outside.
  const size_t colon = address.rfind(':');
  if (colon == std::string_view::npos || address.find(';') != std::string_view::npos) {
    return false;
  }
  const std::string_view port = address.substr(colon + 1);
  if (port.empty() || (port != "*" && port.find_first_not_of("0123456789") != port.npos)) {
    return false;
  }
  const std::string host(address.substr(0, colon));
  if (host == "localhost") {
    return true;
  }
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    in6_addr v6{};
    const std::string inner = host.substr(1, host.size() - 2);
    return ::inet_pton(AF_INET6, inner.c_str(), &v6) == 1 && IN6_IS_ADDR_LOOPBACK(&v6);
  }
  // inet_pton accepts only the dotted quad, so "127.1" or "0x7f.0.0.1" are not local here.
  in_addr v4{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) != 1) {
    return false;  // "*", interface names and DNS names other than localhost
  }
  return (ntohl(v4.s_addr) >> 24) == 127;
}

}  // namespace dca::transport
