// CURVE key files, the ZAP allow-list and endpoint locality, against real ZeroMQ sockets on
// loopback. Every receive has a deadline and every socket lingers 0, so a broken handshake
// fails a test instead of hanging it.
#include "common/transport/curve.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <zmq_addon.hpp>

#include "tests/support/process.h"

namespace dca::transport {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// Long enough for a CURVE handshake on a loaded CI machine; only reached when a test fails.
constexpr milliseconds kDelivery{5000};
// How long "nothing arrives" is watched for.
constexpr milliseconds kSilence{500};

fs::perms Mode(const fs::path& path) {
  return fs::status(path).permissions() & fs::perms::mask;
}

using testing::ReadFile;
using testing::WriteFile;

// Multipart receive with a deadline; nullopt if nothing arrived in time.
std::optional<std::vector<zmq::message_t>> Receive(zmq::socket_t& socket, milliseconds timeout) {
  zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, timeout) <= 0 || (item.revents & ZMQ_POLLIN) == 0) {
    return std::nullopt;
  }
  std::vector<zmq::message_t> frames;
  if (!zmq::recv_multipart(socket, std::back_inserter(frames), zmq::recv_flags::dontwait)) {
    return std::nullopt;
  }
  return frames;
}

zmq::socket_t MakeSocket(zmq::context_t& context, zmq::socket_type type) {
  zmq::socket_t socket(context, type);
  socket.set(zmq::sockopt::linger, 0);
  return socket;
}

std::string BoundEndpoint(zmq::socket_t& socket) {
  socket.bind("tcp://127.0.0.1:*");
  return socket.get(zmq::sockopt::last_endpoint);
}

// Sends without ever blocking: a DEALER whose handshake fails must not stall the test.
void SendHello(zmq::socket_t& dealer) {
  (void)dealer.send(zmq::str_buffer("hello"), zmq::send_flags::dontwait);
}

class CurveKeysTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!zmq_has("curve")) {
      GTEST_SKIP() << "libzmq built without CURVE";
    }
    keys_ = fs::path(temp_.path()) / "keys";
    GenerateKeyDirectory(keys_);
  }

  testing::TempDir temp_;
  fs::path keys_;
};

TEST_F(CurveKeysTest, GenerateKeyDirectoryWritesPrivateFiles) {
  EXPECT_EQ(Mode(keys_), fs::perms::owner_all);
  for (const char* name :
       {"master.public", "master.secret", "worker.public", "worker.secret", "authorized_workers"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::is_regular_file(keys_ / name));
    EXPECT_EQ(Mode(keys_ / name), fs::perms::owner_read | fs::perms::owner_write);
  }
  const std::string master_public = ReadFile(keys_ / "master.public");
  ASSERT_EQ(master_public.size(), 41u);
  EXPECT_EQ(master_public.back(), '\n');
}

TEST_F(CurveKeysTest, GenerateKeyDirectoryRefusesToOverwrite) {
  const std::string secret = ReadFile(keys_ / "master.secret");
  EXPECT_THROW(GenerateKeyDirectory(keys_), std::runtime_error);
  EXPECT_EQ(ReadFile(keys_ / "master.secret"), secret);

  // A single leftover file is enough to refuse, and nothing else is written.
  const fs::path partial = fs::path(temp_.path()) / "partial";
  fs::create_directory(partial);
  WriteFile(partial / "worker.public", "leftover\n");
  EXPECT_THROW(GenerateKeyDirectory(partial), std::runtime_error);
  EXPECT_FALSE(fs::exists(partial / "master.secret"));
}

TEST_F(CurveKeysTest, LoadedKeysMatchTheGeneratedFiles) {
  const ServerKeys server = LoadServerKeys(keys_);
  const ClientKeys client = LoadClientKeys(keys_);
  EXPECT_EQ(server.master.public_key + "\n", ReadFile(keys_ / "master.public"));
  EXPECT_EQ(server.master.secret_key + "\n", ReadFile(keys_ / "master.secret"));
  EXPECT_EQ(client.worker.public_key + "\n", ReadFile(keys_ / "worker.public"));
  EXPECT_EQ(client.worker.secret_key + "\n", ReadFile(keys_ / "worker.secret"));
  EXPECT_EQ(client.master_public_key, server.master.public_key);
  // The shared key of keygen --out has no name: its workers go by the names they give.
  EXPECT_EQ(server.authorized_workers, (AuthorizedWorkers{{client.worker.public_key, ""}}));
}

TEST_F(CurveKeysTest, RefusesSecretReadableByOthers) {
  fs::permissions(keys_ / "master.secret", fs::perms::others_read, fs::perm_options::add);
  try {
    LoadServerKeys(keys_);
    FAIL() << "a world-readable master.secret was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("master.secret"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("chmod 600"), std::string::npos) << e.what();
  }

  fs::permissions(keys_ / "worker.secret", fs::perms::group_read, fs::perm_options::add);
  EXPECT_THROW(LoadClientKeys(keys_), std::runtime_error);
}

TEST_F(CurveKeysTest, RefusesMissingAndMismatchedKeys) {
  fs::remove(keys_ / "worker.secret");
  EXPECT_THROW(LoadClientKeys(keys_), std::runtime_error);

  // A public key from another pair: the handshake would fail silently later, so loading fails.
  WriteFile(keys_ / "master.public", GenerateKeyPair().public_key + "\n");
  try {
    LoadServerKeys(keys_);
    FAIL() << "a master.public of another key pair was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("master.public"), std::string::npos) << e.what();
  }
}

TEST_F(CurveKeysTest, AuthorizedWorkersAllowsCommentsAndBlankLines) {
  const std::string first = LoadClientKeys(keys_).worker.public_key;
  const std::string second = GenerateKeyPair().public_key;
  // '#' is a Z85 digit (never a key's first), so a '#' inside a key must not start a comment.
  std::string hash_key;
  for (int i = 0; i < 10000 && hash_key.empty(); ++i) {
    const std::string key = GenerateKeyPair().public_key;
    if (key.find('#') != std::string::npos) {
      hash_key = key;
    }
  }
  ASSERT_FALSE(hash_key.empty());
  WriteFile(keys_ / "authorized_workers", "# lab machines\n\n  " + first + "\n" + second +
                                              "   # node 2\n" + hash_key + "\n#" + "\n");
  fs::permissions(keys_ / "authorized_workers", fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(KeysOf(LoadServerKeys(keys_).authorized_workers),
            (std::set<std::string>{first, second, hash_key}));
}

TEST_F(CurveKeysTest, AuthorizedWorkersNamesTheKeysOfOneWorker) {
  const std::string shared = LoadClientKeys(keys_).worker.public_key;
  const std::string node1 = GenerateKeyPair().public_key;
  const std::string node2 = GenerateKeyPair().public_key;
  WriteFile(keys_ / "authorized_workers",
            shared + "  # everyone\nnode-1 " + node1 + "\n\tlab_pc.2\t" + node2 + "   # desk 2\n");
  fs::permissions(keys_ / "authorized_workers", fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(LoadServerKeys(keys_).authorized_workers,
            (AuthorizedWorkers{{shared, ""}, {node1, "node-1"}, {node2, "lab_pc.2"}}));
}

TEST_F(CurveKeysTest, AddWorkerKeyGivesAWorkerItsOwnKeysAndListsThemByName) {
  const fs::path node = AddWorkerKey(keys_, "node-7");
  EXPECT_EQ(node, keys_ / "node-7");
  for (const char* name : {"worker.public", "worker.secret", "master.public"}) {
    EXPECT_EQ(fs::status(node / name).permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write)
        << name;
  }
  const ClientKeys client = LoadClientKeys(node);  // what the worker's --keys reads
  const ServerKeys server = LoadServerKeys(keys_);
  EXPECT_EQ(client.master_public_key, server.master.public_key);
  EXPECT_EQ(server.authorized_workers.at(client.worker.public_key), "node-7");
  EXPECT_EQ(server.authorized_workers.size(), 2u) << "the shared key stays";

  EXPECT_THROW(AddWorkerKey(keys_, "node-7"), std::runtime_error) << "a name is given once";
  fs::remove_all(node);
  try {
    AddWorkerKey(keys_, "node-7");
    ADD_FAILURE() << "a listed name was given a second key";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("lists a worker 'node-7' already"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(AddWorkerKey(keys_, "../escape"), std::runtime_error);
  EXPECT_THROW(AddWorkerKey(keys_, ""), std::runtime_error);
  EXPECT_FALSE(fs::exists(keys_.parent_path() / "escape"));

  // Into a directory without master keys: they are made first, and no shared worker key.
  const fs::path fresh = keys_.parent_path() / "fresh-keys";
  AddWorkerKey(fresh, "n1");
  AddWorkerKey(fresh, "n2");
  const ServerKeys fresh_server = LoadServerKeys(fresh);
  EXPECT_EQ(fresh_server.authorized_workers.size(), 2u);
  EXPECT_EQ(LoadClientKeys(fresh / "n2").master_public_key, fresh_server.master.public_key);
  EXPECT_FALSE(fs::exists(fresh / "worker.secret"));
}

TEST_F(CurveKeysTest, MalformedAuthorizedWorkersLineIsReportedWithItsNumber) {
  const std::string key = LoadClientKeys(keys_).worker.public_key;
  std::string bad_character = key;
  bad_character[7] = '~';  // not in the Z85 alphabet
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"# ok\n" + key + "\n\nnot-a-key\n", ":4:"},
      {key + "\n" + bad_character + "\n", ":2:"},
      {key.substr(0, 39) + "\n", ":1:"},
      {key + " trailing words\n", ":1:"},
      // Named lines (NAME KEY): a key names one worker.
      {"node1 " + key + "\nnode2 " + key + "\n", ":2: the key is listed twice"},
      {"no/de " + key + "\n", ":1: expected a worker name"},
      {"node1 " + key + " node2\n", ":1: unexpected text after the key"},
      {"node1 node2\n", ":1: expected a Z85-encoded CURVE public key"},
  };
  for (const auto& [text, where] : cases) {
    SCOPED_TRACE(text);
    WriteFile(keys_ / "authorized_workers", text);
    try {
      LoadServerKeys(keys_);
      ADD_FAILURE() << "accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("authorized_workers" + where), std::string::npos)
          << e.what();
    }
  }
}

TEST_F(CurveKeysTest, EmptyOrWritableAllowListIsRefused) {
  WriteFile(keys_ / "authorized_workers", "# nobody yet\n");
  EXPECT_THROW(LoadServerKeys(keys_), std::runtime_error);

  WriteFile(keys_ / "authorized_workers", LoadClientKeys(keys_).worker.public_key + "\n");
  fs::permissions(keys_ / "authorized_workers", fs::perms::others_write, fs::perm_options::add);
  EXPECT_THROW(LoadServerKeys(keys_), std::runtime_error);
}

// A ROUTER master with CURVE and the ZAP handler, as dca-master sets it up: handler first.
class CurveLinkTest : public CurveKeysTest {
 protected:
  void SetUp() override {
    CurveKeysTest::SetUp();
    if (IsSkipped()) {
      return;
    }
    server_keys_ = LoadServerKeys(keys_);
    client_keys_ = LoadClientKeys(keys_);
    zap_.emplace(context_, KeysOf(server_keys_.authorized_workers));
    zap_->Start();
    router_ = MakeSocket(context_, zmq::socket_type::router);
    MakeCurveServer(router_, server_keys_.master);
    endpoint_ = BoundEndpoint(router_);
  }

  zmq::socket_t Connect(const std::optional<ClientKeys>& keys) {
    zmq::socket_t dealer = MakeSocket(context_, zmq::socket_type::dealer);
    if (keys) {
      MakeCurveClient(dealer, *keys);
    }
    dealer.connect(endpoint_);
    return dealer;
  }

  // Waits until the handler has refused someone, so "nothing arrived" is not just "too early".
  bool AwaitRefusal(int64_t before) {
    const auto deadline = std::chrono::steady_clock::now() + kDelivery;
    while (zap_->refused() <= before && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(10));
    }
    return zap_->refused() > before;
  }

  // Declared first so that it is destroyed last, after every socket and the handler.
  zmq::context_t context_;
  ServerKeys server_keys_;
  ClientKeys client_keys_;
  std::optional<ZapHandler> zap_;
  zmq::socket_t router_;
  std::string endpoint_;
};

TEST_F(CurveLinkTest, ListedWorkerIsAdmitted) {
  zmq::socket_t dealer = Connect(client_keys_);
  SendHello(dealer);
  auto frames = Receive(router_, kDelivery);
  ASSERT_TRUE(frames.has_value()) << "the listed worker's message did not arrive";
  ASSERT_EQ(frames->size(), 2u);  // routing id, payload
  EXPECT_EQ((*frames)[1].to_string(), "hello");
  // The handler's user id travels with each message: the worker's public key.
  EXPECT_STREQ((*frames)[1].gets("User-Id"), client_keys_.worker.public_key.c_str());
  EXPECT_GE(zap_->requests(), 1);
  EXPECT_EQ(zap_->refused(), 0);
  EXPECT_TRUE(zap_->healthy());

  // And the master can answer over the same link.
  router_.send((*frames)[0], zmq::send_flags::sndmore);
  router_.send(zmq::str_buffer("welcome"), zmq::send_flags::none);
  auto reply = Receive(dealer, kDelivery);
  ASSERT_TRUE(reply.has_value());
  EXPECT_EQ((*reply)[0].to_string(), "welcome");
}

TEST_F(CurveLinkTest, UnlistedKeyIsRefused) {
  ClientKeys stranger = client_keys_;
  stranger.worker = GenerateKeyPair();
  zmq::socket_t dealer = Connect(stranger);
  SendHello(dealer);
  EXPECT_TRUE(AwaitRefusal(0)) << "the ZAP handler never refused the unlisted key";
  EXPECT_FALSE(Receive(router_, kSilence).has_value()) << "an unlisted worker got through";
  EXPECT_TRUE(zap_->healthy());
}

TEST_F(CurveLinkTest, AKeyTakenOffTheListIsRefusedFromItsNextConnectionOn) {
  zmq::socket_t before = Connect(client_keys_);
  SendHello(before);
  ASSERT_TRUE(Receive(router_, kDelivery).has_value());
  zap_->SetAuthorized({GenerateKeyPair().public_key});  // a reloaded list without the key
  zmq::socket_t after = Connect(client_keys_);
  SendHello(after);
  EXPECT_TRUE(AwaitRefusal(0)) << "the removed key was admitted again";
  EXPECT_FALSE(Receive(router_, kSilence).has_value());
}

TEST_F(CurveLinkTest, KeylessClientIsRefused) {
  zmq::socket_t dealer = Connect(std::nullopt);
  SendHello(dealer);
  EXPECT_FALSE(Receive(router_, kSilence).has_value()) << "a plain-text client got through";
}

TEST_F(CurveLinkTest, ClientWithWrongServerKeyGetsNowhere) {
  ClientKeys confused = client_keys_;
  confused.master_public_key = GenerateKeyPair().public_key;
  zmq::socket_t dealer = Connect(confused);
  SendHello(dealer);
  EXPECT_FALSE(Receive(router_, kSilence).has_value());
}

TEST_F(CurveLinkTest, SecondHandlerOnTheSameContextFailsToStart) {
  ZapHandler second(context_, KeysOf(server_keys_.authorized_workers));
  EXPECT_THROW(second.Start(), std::runtime_error);
  EXPECT_TRUE(zap_->healthy());
}

// Speaks RFC 27 to the handler directly, the way libzmq does, to check the reply frames.
TEST_F(CurveLinkTest, AnswersZapRequestsPerRfc27) {
  zmq::socket_t client = MakeSocket(context_, zmq::socket_type::req);
  client.connect("inproc://zeromq.zap.01");
  const auto ask = [&](const std::string& mechanism, const std::string& credential) {
    std::vector<std::string> request = {"1.0", "42", "dca", "192.0.2.1", "", mechanism};
    if (!credential.empty()) {
      request.push_back(credential);
    }
    for (size_t i = 0; i < request.size(); ++i) {
      client.send(zmq::buffer(request[i]),
                  i + 1 < request.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    }
    auto reply = Receive(client, kDelivery);
    std::vector<std::string> texts;
    if (reply) {
      for (const zmq::message_t& frame : *reply) {
        texts.push_back(frame.to_string());
      }
    }
    return texts;
  };

  uint8_t binary[32];
  ASSERT_NE(zmq_z85_decode(binary, client_keys_.worker.public_key.c_str()), nullptr);
  const std::string listed(reinterpret_cast<const char*>(binary), sizeof binary);
  std::vector<std::string> reply = ask("CURVE", listed);
  ASSERT_EQ(reply.size(), 6u);
  EXPECT_EQ(reply[0], "1.0");
  EXPECT_EQ(reply[1], "42");
  EXPECT_EQ(reply[2], "200");
  EXPECT_EQ(reply[4], client_keys_.worker.public_key);
  EXPECT_EQ(reply[5], "");

  const std::string unlisted(32, '\x01');
  reply = ask("CURVE", unlisted);
  ASSERT_EQ(reply.size(), 6u);
  EXPECT_EQ(reply[2], "400");
  EXPECT_EQ(reply[4], "");

  reply = ask("NULL", "");
  ASSERT_EQ(reply.size(), 6u);
  EXPECT_EQ(reply[2], "400");

  reply = ask("PLAIN", "user");
  ASSERT_EQ(reply.size(), 6u);
  EXPECT_EQ(reply[2], "400");

  EXPECT_EQ(zap_->requests(), 4);
  EXPECT_EQ(zap_->refused(), 3);
}

TEST_F(CurveLinkTest, DestructorStopsTheHandlerPromptly) {
  const auto start = std::chrono::steady_clock::now();
  zap_.reset();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

// The master polls healthy() and stops when the handler is gone.
TEST_F(CurveLinkTest, HandlerReportsItsDeath) {
  EXPECT_TRUE(zap_->healthy());
  context_.shutdown();  // the handler's next poll fails with ETERM
  const auto deadline = std::chrono::steady_clock::now() + kDelivery;
  while (zap_->healthy() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  EXPECT_FALSE(zap_->healthy());
}

// Why the handler is mandatory: with no ZAP handler in the context, libzmq lets every CURVE
// client in, whatever its key.
TEST_F(CurveKeysTest, WithoutZapHandlerCurveAdmitsAnyKey) {
  zmq::context_t context;
  zmq::socket_t router = MakeSocket(context, zmq::socket_type::router);
  MakeCurveServer(router, LoadServerKeys(keys_).master);
  const std::string endpoint = BoundEndpoint(router);

  ClientKeys stranger = LoadClientKeys(keys_);
  stranger.worker = GenerateKeyPair();
  zmq::socket_t dealer = MakeSocket(context, zmq::socket_type::dealer);
  MakeCurveClient(dealer, stranger);
  dealer.connect(endpoint);
  SendHello(dealer);
  EXPECT_TRUE(Receive(router, kDelivery).has_value())
      << "libzmq now refuses without a handler; the fail-open note in curve.h is out of date";
}

// Without keys only what no other user can reach: an ipc path (permissions on connect) and
// inproc. TCP on loopback is every user's, an abstract ipc name anyone's.
TEST(IsPrivateEndpointTest, OnlyIpcPathsAndInprocArePrivate) {
  for (const char* endpoint :
       {"ipc:///tmp/dca-Ab12Cd/broker", "ipc://runs/x.sock", "inproc://master"}) {
    EXPECT_TRUE(IsPrivateEndpoint(endpoint)) << endpoint;
  }
  for (const char* endpoint :
       {"tcp://127.0.0.1:5555", "tcp://127.0.0.1:*", "tcp://localhost:1", "tcp://[::1]:5555",
        "tcp://*:5555", "ipc://@dca", "ipc://", "", "udp://127.0.0.1:5555"}) {
    EXPECT_FALSE(IsPrivateEndpoint(endpoint)) << endpoint;
  }
}

TEST(IsLocalEndpointTest, LoopbackIpcAndInprocAreLocal) {
  for (const char* endpoint : {"tcp://127.0.0.1:5555", "tcp://127.0.0.1:*", "tcp://127.1.2.3:80",
                               "tcp://localhost:5555", "tcp://[::1]:5555", "tcp://[::1]:*",
                               "ipc:///tmp/dca.sock", "ipc://@dca", "inproc://master"}) {
    EXPECT_TRUE(IsLocalEndpoint(endpoint)) << endpoint;
  }
}

TEST(IsLocalEndpointTest, EverythingElseIsNot) {
  for (const char* endpoint : {"tcp://*:5555",
                               "tcp://0.0.0.0:5555",
                               "tcp://192.168.1.10:5555",
                               "tcp://10.0.0.1:*",
                               "tcp://[::]:5555",
                               "tcp://[::ffff:10.0.0.1]:5555",
                               "tcp://eth0:5555",
                               "tcp://example.org:5555",
                               "tcp://localhost.example.org:5555",
                               "tcp://127.0.0.1",
                               "tcp://127.0.0.1:",
                               "tcp://127.0.0.1:port",
                               "tcp://128.0.0.1:5555",
                               "tcp://127.1:5555",
                               "tcp://10.0.0.1:0;127.0.0.1:5555",
                               "tcp://::1:5555",
                               "udp://127.0.0.1:5555",
                               "ws://127.0.0.1:5555",
                               "pgm://127.0.0.1;239.192.1.1:5555",
                               "",
                               "tcp://"}) {
    EXPECT_FALSE(IsLocalEndpoint(endpoint)) << endpoint;
  }
}

}  // namespace
}  // namespace dca::transport
