// The region registry against a real etcd (a throwaway one per test on free
// loopback ports; skipped with a message where etcd is not installed):
// the gateway client, claims by compare-and-swap, takeover of a released
// region, hand-back to the configured owner, fencing when etcd stops
// answering, and a lost lease.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "coord/etcd_client.hpp"
#include "coord/region_coordinator.hpp"

extern char** environ;

namespace terraloc::service {
namespace {

using std::chrono::milliseconds;
namespace fs = std::filesystem;

int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t n = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
    ::close(fd);
    return 0;
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

bool have_etcd() { return std::system("command -v etcd >/dev/null 2>&1") == 0; }

/// One etcd process on loopback, its data in a temporary directory.
class Etcd {
 public:
  Etcd() : dir_(fs::temp_directory_path() / ("terraloc-etcd-" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    client_ = free_port();
    const int peer = free_port();
    url_ = "http://127.0.0.1:" + std::to_string(client_);
    const std::string peer_url = "http://127.0.0.1:" + std::to_string(peer);
    const std::string log = (dir_ / "etcd.log").string();
    std::vector<std::string> args = {"etcd",
                                     "--name=t",
                                     "--data-dir=" + (dir_ / "data").string(),
                                     "--listen-client-urls=" + url_,
                                     "--advertise-client-urls=" + url_,
                                     "--listen-peer-urls=" + peer_url,
                                     "--initial-advertise-peer-urls=" + peer_url,
                                     "--initial-cluster=t=" + peer_url};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    if (posix_spawnp(&pid_, "etcd", &fa, nullptr, argv.data(), environ) != 0) pid_ = 0;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Etcd() {
    if (pid_ > 0) {
      ::kill(pid_, SIGCONT);
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  /// Waits until it answers (up to 10 s).
  bool ready() const {
    auto c = EtcdClient::create(url_, milliseconds(500));
    if (!c) return false;
    for (int i = 0; i < 100 && pid_ > 0; ++i) {
      if ((*c)->range_prefix("/").ok()) return true;
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) return false;  // exited (see etcd.log)
      std::this_thread::sleep_for(milliseconds(100));
    }
    return false;
  }
  void pause() const { ::kill(pid_, SIGSTOP); }
  void resume() const { ::kill(pid_, SIGCONT); }
  const std::string& url() const { return url_; }

 private:
  fs::path dir_;
  int client_ = 0;
  pid_t pid_ = 0;
  std::string url_;
};

class Registry : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!have_etcd()) GTEST_SKIP() << "etcd is not installed (scripts/setup installs etcd-server)";
    etcd_ = std::make_unique<Etcd>();
    ASSERT_TRUE(etcd_->ready()) << "etcd did not start on " << etcd_->url();
  }
  std::unique_ptr<EtcdClient> client(int timeout_ms = 1000) const {
    auto c = EtcdClient::create(etcd_->url(), milliseconds(timeout_ms));
    EXPECT_TRUE(c.ok()) << c.error();
    return c.ok() ? std::move(c).value() : nullptr;
  }
  ShardOptions shard(std::vector<std::uint32_t> own, std::vector<std::uint32_t> backup) const {
    ShardOptions o;
    o.regions = 3;
    o.own = std::move(own);
    o.backup = std::move(backup);
    o.coordinator = etcd_->url();
    o.prefix = "/test";
    o.lease_ttl_s = 2;
    o.poll_s = 0.1;
    o.request_timeout_s = 0.3;
    o.claim_wait_s = 0.3;
    return o;
  }
  std::unique_ptr<Etcd> etcd_;
};

TEST(EtcdClient, Base64RoundTripsAnyBytesAndRejectsBadText) {
  for (const std::string& s : {std::string(), std::string("a"), std::string("ab"), std::string("abc"),
                              std::string("/terraloc/regions/0/owner"), std::string("\0\xff\x10 z", 5)})
    EXPECT_EQ(EtcdClient::unbase64(EtcdClient::base64(s)).value_or("?"), s);
  EXPECT_EQ(EtcdClient::base64("/t/"), "L3Qv");
  EXPECT_FALSE(EtcdClient::unbase64("abc").has_value());    // not a multiple of 4
  EXPECT_FALSE(EtcdClient::unbase64("ab!d").has_value());   // not the alphabet
  EXPECT_FALSE(EtcdClient::unbase64("a=bc").has_value());   // padding inside
}

TEST(EtcdClient, ABadOrUnreachableUrlIsNamedInTheError) {
  auto bad = EtcdClient::create("127.0.0.1:2379", milliseconds(200));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("127.0.0.1:2379"), std::string::npos) << bad.error();
  for (const char* u : {"http://", "http://:2379", "http://host", "http://host:", "http://host:12a",
                        "http://host:123456", "http://ho st:2379", "https://host:2379", "http://[::1:2379",
                        "http://[g::1]:2379", "http://host:2379/v3"})
    EXPECT_FALSE(EtcdClient::create(u, milliseconds(200)).ok()) << u;
  EXPECT_FALSE(EtcdClient::create("http://host:0", milliseconds(200)).ok());
  EXPECT_FALSE(EtcdClient::create("http://host:65536", milliseconds(200)).ok());
  for (const char* u : {"http://etcd-0.terraloc-etcd:2379", "http://127.0.0.1:2379/", "http://[::1]:2379"})
    EXPECT_TRUE(EtcdClient::create(u, milliseconds(200)).ok()) << u;
  auto c = EtcdClient::create("http://127.0.0.1:" + std::to_string(free_port()), milliseconds(200));
  ASSERT_TRUE(c.ok()) << c.error();
  auto g = (*c)->grant(2);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().find("http://127.0.0.1:"), std::string::npos) << g.error();
  EXPECT_NE(g.error().find("/v3/lease/grant"), std::string::npos) << g.error();
}

TEST_F(Registry, KeysAreCreatedOnceAndMovedOnlyByTheirHolder) {
  auto c = client();
  auto la = c->grant(5), lb = c->grant(5);
  ASSERT_TRUE(la.ok() && lb.ok()) << la.error() << lb.error();
  EXPECT_EQ(la->ttl_s, 5);
  EXPECT_TRUE(c->create_if_absent("/t/k", "a", la->id).value());
  EXPECT_FALSE(c->create_if_absent("/t/k", "b", lb->id).value());  // already there: untouched
  auto kvs = c->range_prefix("/t/");
  ASSERT_TRUE(kvs.ok()) << kvs.error();
  ASSERT_EQ(kvs->size(), 1u);
  EXPECT_EQ((*kvs)[0].key, "/t/k");
  EXPECT_EQ((*kvs)[0].value, "a");
  EXPECT_EQ((*kvs)[0].lease, la->id);
  EXPECT_FALSE(c->swap_if_held("/t/k", "b", lb->id, "c", lb->id).value());  // not b's
  EXPECT_FALSE(c->swap_if_held("/t/k", "a", lb->id, "b", lb->id).value());  // a's value, wrong lease
  EXPECT_TRUE(c->swap_if_held("/t/k", "a", la->id, "b", lb->id).value());
  kvs = c->range_prefix("/t/");
  ASSERT_EQ(kvs->size(), 1u);
  EXPECT_EQ((*kvs)[0].value, "b");
  EXPECT_EQ((*kvs)[0].lease, lb->id);
  EXPECT_FALSE(c->delete_if_held("/t/k", "a", la->id).value());
  EXPECT_TRUE(c->delete_if_held("/t/k", "b", lb->id).value());
  EXPECT_TRUE(c->range_prefix("/t/")->empty());
  // A revoked lease takes its keys with it; its keep-alive reports it gone.
  EXPECT_TRUE(c->create_if_absent("/t/k", "a", la->id).value());
  EXPECT_TRUE(c->keep_alive(la->id)->ttl_s > 0);
  ASSERT_TRUE(c->revoke(la->id).ok());
  EXPECT_TRUE(c->range_prefix("/t/")->empty());
  auto gone = c->keep_alive(la->id);
  ASSERT_TRUE(gone.ok()) << gone.error();
  EXPECT_LE(gone->ttl_s, 0);
}

TEST_F(Registry, OwnersClaimBackupsTakeOverAndTheOwnerGetsItsRegionBack) {
  RegionOwnership oa("a"), ob("b");
  std::vector<std::uint32_t> listened_a;
  RegionCoordinator a(shard({0}, {1}), "a", oa, client(),
                      [&](const std::vector<std::uint32_t>& r) { listened_a.insert(listened_a.end(), r.begin(), r.end()); });
  ASSERT_TRUE(a.claim().ok());
  EXPECT_EQ(oa.owned(), std::vector<std::uint32_t>{0});  // region 1 was never held: "a" waits claim_wait_s
  auto b = std::make_unique<RegionCoordinator>(shard({1}, {0}), "b", ob, client(), nullptr);
  ASSERT_TRUE(b->claim().ok());
  EXPECT_EQ(ob.owned(), std::vector<std::uint32_t>{1});
  std::this_thread::sleep_for(milliseconds(400));
  a.poll_once();
  EXPECT_EQ(oa.owned(), std::vector<std::uint32_t>{0});  // held by "b": not taken
  EXPECT_TRUE(oa.has_live_owner(1, RegionOwnership::Clock::now()));
  // "b" stops and releases its lease: "a" takes region 1 at its next poll.
  b->stop(/*release=*/true);
  EXPECT_FALSE(ob.serving());
  a.poll_once();
  EXPECT_EQ(oa.owned(), (std::vector<std::uint32_t>{0, 1}));
  EXPECT_EQ(listened_a, (std::vector<std::uint32_t>{0, 1}));
  // "b" returns: it asks region 1 back; "a" hands the key over; "b" holds it.
  RegionOwnership ob2("b");
  RegionCoordinator b2(shard({1}, {0}), "b", ob2, client(), nullptr);
  ASSERT_TRUE(b2.claim().ok());
  EXPECT_TRUE(ob2.owned().empty());
  EXPECT_TRUE(ob2.asked_back(1));
  EXPECT_TRUE(ob2.accepts(1));
  a.poll_once();
  EXPECT_EQ(oa.owned(), std::vector<std::uint32_t>{0});
  EXPECT_EQ(a.stats().handed_back, 1u);
  EXPECT_TRUE(oa.has_live_owner(1, RegionOwnership::Clock::now()));
  b2.poll_once();
  EXPECT_EQ(ob2.owned(), std::vector<std::uint32_t>{1});
  EXPECT_FALSE(ob2.asked_back(1));
  // The want key went with the claim.
  auto kvs = client()->range_prefix("/test/regions/1/");
  ASSERT_TRUE(kvs.ok());
  ASSERT_EQ(kvs->size(), 1u);
  EXPECT_EQ((*kvs)[0].key, "/test/regions/1/owner");
  EXPECT_EQ((*kvs)[0].value, "b");
}

TEST_F(Registry, AServerStopsServingBeforeItsLeaseCanExpireWhenEtcdStopsAnswering) {
  RegionOwnership o("a");
  // TTL 8 s, fence margin 2 s: etcd is resumed within a poll (<= 0.6 s) of
  // the fence, 1.4 s before the lease could expire at etcd (a paused etcd
  // still expires leases by the clock when it resumes; with a 2 s TTL a
  // slow sanitized poll let that happen).
  ShardOptions opts = shard({0}, {});
  opts.lease_ttl_s = 8;
  RegionCoordinator a(opts, "a", o, client(300), nullptr);
  ASSERT_TRUE(a.claim().ok());
  ASSERT_TRUE(o.owns(0));
  etcd_->pause();
  const auto paused = std::chrono::steady_clock::now();
  // Keep-alives time out; the fence (TTL 8 s - margin 2 s after the last one) stops it.
  while (o.owns(0) && std::chrono::steady_clock::now() - paused < std::chrono::seconds(10)) {
    a.poll_once();
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_FALSE(o.owns(0));
  EXPECT_FALSE(o.serving());
  // The fence lies before the lease could expire at etcd (last keep-alive,
  // before the pause, plus the TTL), whatever the polls cost.
  EXPECT_LT(o.view().fence, paused + std::chrono::seconds(8));
  EXPECT_GT(a.stats().poll_failures, 0u);
  EXPECT_NE(a.stats().last_error.find(etcd_->url()), std::string::npos) << a.stats().last_error;
  etcd_->resume();
  // Back within the TTL... or later: etcd's leases restart their TTL on its
  // return, so the same lease is kept and the region is served again.
  for (int i = 0; i < 30 && !o.owns(0); ++i) {
    a.poll_once();
    std::this_thread::sleep_for(milliseconds(100));
  }
  EXPECT_TRUE(o.owns(0));
  EXPECT_EQ(a.stats().leases_lost, 0u);
}

TEST_F(Registry, ALostLeaseGivesUpEveryRegionAndTheServerClaimsAgainOnANewOne) {
  RegionOwnership o("a");
  RegionCoordinator a(shard({0}, {}), "a", o, client(), nullptr);
  ASSERT_TRUE(a.claim().ok());
  ASSERT_TRUE(o.owns(0));
  // No keep-alive for longer than the TTL (a stalled process): the lease expires at etcd.
  std::this_thread::sleep_for(milliseconds(3500));
  EXPECT_FALSE(o.owns(0));  // fenced long before
  a.poll_once();            // sees the lease gone, takes a new one, claims region 0 again
  EXPECT_EQ(a.stats().leases_lost, 1u);
  EXPECT_EQ(a.stats().leases_granted, 2u);
  EXPECT_TRUE(o.owns(0));
}

TEST_F(Registry, ARegionLostWithTheLeaseIsForfeitedUntilItIsHandedBack) {
  RegionOwnership oa("a"), ob("b");
  RegionCoordinator a(shard({0}, {}), "a", oa, client(), nullptr);
  RegionCoordinator b(shard({1}, {0}), "b", ob, client(), nullptr);
  ASSERT_TRUE(a.claim().ok());
  ASSERT_TRUE(b.claim().ok());
  ASSERT_TRUE(oa.owns(0));
  std::this_thread::sleep_for(milliseconds(3500));  // "a" stalls past its lease; "b" keeps its own alive
  b.poll_once();
  EXPECT_EQ(ob.owned(), (std::vector<std::uint32_t>{0, 1}));  // taken: "a"'s key expired
  a.poll_once();  // "a" continues: lease gone, region 0 held by "b"
  EXPECT_TRUE(oa.forfeited(0));  // its sessions of region 0 are stale: dropped, not handed on
  EXPECT_FALSE(oa.owns(0));
  // Not asked back at once (its DDS traffic is a backlog, its peers may be
  // re-matching it): only after max(2 s, TTL) of both keeping their leases.
  const auto lost = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point asked{};
  for (int i = 0; i < 60 && !oa.owns(0); ++i) {
    std::this_thread::sleep_for(milliseconds(100));
    b.poll_once();  // hands region 0 back once asked
    a.poll_once();
    if (oa.asked_back(0) && asked == std::chrono::steady_clock::time_point{}) asked = std::chrono::steady_clock::now();
  }
  EXPECT_GE(asked - lost, std::chrono::milliseconds(1900));
  EXPECT_TRUE(oa.owns(0));
  EXPECT_FALSE(oa.forfeited(0));
  EXPECT_EQ(ob.owned(), std::vector<std::uint32_t>{1});
}

TEST_F(Registry, AnUnreachableRegistryFailsTheClaimSayingWhere) {
  RegionOwnership o("a");
  ShardOptions s = shard({0}, {});
  s.coordinator = "http://127.0.0.1:" + std::to_string(free_port());
  auto c = EtcdClient::create(s.coordinator, milliseconds(300));
  ASSERT_TRUE(c.ok());
  RegionCoordinator a(s, "a", o, std::move(c).value(), nullptr);
  const Status st = a.claim();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("unreachable"), std::string::npos) << st.error();
  EXPECT_NE(st.error().find(s.coordinator), std::string::npos) << st.error();
  EXPECT_FALSE(o.serving());
}

}  // namespace
}  // namespace terraloc::service
