// Implementation of the capped, poll-driven operator HTTP connections.
#include "ops/http_connections.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

namespace terraloc::service {
namespace {

using Clock = std::chrono::steady_clock;

struct Conn {
  int fd = -1;
  std::string buf;      ///< bytes received and not yet consumed from `pos`
  std::size_t pos = 0;  ///< consumed prefix of buf
  Clock::time_point deadline;
  std::size_t requests = 0;
  bool close_after = false;
};

thread_local Conn* t_current = nullptr;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

int ms_until(Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, INT_MAX));
}

bool wait_for(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, ms_until(deadline));
    if (r > 0) return (p.revents & (events | POLLHUP | POLLERR)) != 0;
    if (r == 0 || errno != EINTR) return false;
  }
}

/// Length of the buffered complete request head (request line and headers),
/// 0 while it is incomplete.
std::size_t head_length(const Conn& c) {
  const std::string_view b(c.buf.data() + c.pos, c.buf.size() - c.pos);
  const std::size_t crlf = b.find("\r\n\r\n"), lf = b.find("\n\n");
  const std::size_t end = std::min(crlf == b.npos ? b.npos : crlf + 4, lf == b.npos ? b.npos : lf + 2);
  return end == b.npos ? 0 : end;
}
bool has_head(const Conn& c) { return head_length(c) > 0; }

void endpoint(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage a{};
  socklen_t len = sizeof a;
  const int r = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &len)
                     : ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  char host[NI_MAXHOST] = "";
  char serv[NI_MAXSERV] = "";
  if (r == 0 && ::getnameinfo(reinterpret_cast<sockaddr*>(&a), len, host, sizeof host, serv, sizeof serv,
                              NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
    ip = host;
    port = std::atoi(serv);
  }
}

/// One request's view of a connection: buffered head bytes first, then the
/// socket, every wait bounded by the request's deadlines.
class ConnStream final : public httplib::Stream {
 public:
  ConnStream(Conn& c, Clock::time_point read_deadline, Clock::time_point write_deadline)
      : c_(c), read_deadline_(read_deadline), write_deadline_(write_deadline) {}

  bool is_readable() const override { return c_.pos < c_.buf.size() || wait_for(c_.fd, POLLIN, read_deadline_); }
  bool is_writable() const override { return wait_for(c_.fd, POLLOUT, write_deadline_); }

  ssize_t read(char* ptr, size_t size) override {
    if (c_.pos < c_.buf.size()) {
      const std::size_t n = std::min(size, c_.buf.size() - c_.pos);
      std::memcpy(ptr, c_.buf.data() + c_.pos, n);
      c_.pos += n;
      return static_cast<ssize_t>(n);
    }
    for (;;) {
      if (!wait_for(c_.fd, POLLIN, read_deadline_)) return -1;
      const ssize_t n = ::recv(c_.fd, ptr, size, 0);
      if (n >= 0 || (errno != EAGAIN && errno != EINTR)) return n;
    }
  }
  ssize_t write(const char* ptr, size_t size) override {
    for (;;) {
      if (!wait_for(c_.fd, POLLOUT, write_deadline_)) return -1;
      const ssize_t n = ::send(c_.fd, ptr, size, MSG_NOSIGNAL);
      if (n >= 0 || (errno != EAGAIN && errno != EINTR)) return n;
    }
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { endpoint(c_.fd, true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { endpoint(c_.fd, false, ip, port); }
  socket_t socket() const override { return c_.fd; }

 private:
  Conn& c_;
  Clock::time_point read_deadline_, write_deadline_;
};

}  // namespace

Status HttpConnectionLimits::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (max_connections < 1 || max_connections > 4096) return fail("http.max_connections must be in [1, 4096]");
  if (threads < 1 || threads > 64) return fail("http.threads must be in [1, 64]");
  if (!(idle_timeout_s >= 0.05 && idle_timeout_s <= 3600))
    return fail("http.idle_timeout_s must be in [0.05, 3600] s");
  if (!(write_timeout_s >= 0.05 && write_timeout_s <= 3600))
    return fail("http.write_timeout_s must be in [0.05, 3600] s");
  if (keep_alive_max_requests < 1 || keep_alive_max_requests > 100000)
    return fail("http.keep_alive_max_requests must be in [1, 100000]");
  if (max_head_bytes < 1024 || max_head_bytes > (1u << 20)) return fail("http.max_head_bytes must be in [1 KiB, 1 MiB]");
  return Status::Ok();
}

struct HttpConnections::Impl {
  HttpRouter& router;
  HttpConnectionLimits lim;
  int listen_fd = -1;
  int wake[2] = {-1, -1};
  std::thread poller;
  std::vector<std::thread> workers;

  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;
  std::deque<std::unique_ptr<Conn>> ready;     ///< complete heads, for the workers
  std::vector<std::unique_ptr<Conn>> handback;  ///< kept-alive connections, back to the poller

  std::atomic<std::uint64_t> accepted{0}, refused{0}, timed_out{0}, oversized{0}, requests{0}, open{0};

  Impl(HttpRouter& r, HttpConnectionLimits l) : router(r), lim(l) {}

  void close_conn(Conn& c) {
    if (c.fd >= 0) {
      ::close(c.fd);
      c.fd = -1;
      open--;
    }
  }
  void poke() const {
    const char b = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake[1], &b, 1);
  }
  void to_workers(std::unique_ptr<Conn> c) {
    {
      std::lock_guard lock(mu);
      ready.push_back(std::move(c));
    }
    cv.notify_one();
  }

  void accept_all(std::vector<std::unique_ptr<Conn>>& waiting) {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd < 0) return;  // EAGAIN, or out of descriptors: poll again
      if (open.load() >= lim.max_connections) {
        refused++;  // before the close: who has seen the close sees it counted
        ::close(fd);
        continue;
      }
      accepted++;
      open++;
      auto c = std::make_unique<Conn>();
      c->fd = fd;
      c->deadline = Clock::now() + seconds(lim.idle_timeout_s);
      waiting.push_back(std::move(c));
    }
  }

  /// Reads what arrived; true when the connection leaves `waiting` (handed to
  /// a worker or closed).
  bool receive(std::unique_ptr<Conn>& c) {
    char tmp[4096];
    const ssize_t n = ::recv(c->fd, tmp, sizeof tmp, 0);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return false;
    if (n <= 0) {
      close_conn(*c);
      return true;
    }
    c->buf.append(tmp, static_cast<std::size_t>(n));
    const std::size_t head = head_length(*c);
    if (head > 0 && head <= lim.max_head_bytes) {
      to_workers(std::move(c));
      return true;
    }
    if (head > 0 || c->buf.size() - c->pos > lim.max_head_bytes) {
      static const char k431[] =
          "HTTP/1.1 431 Request Header Fields Too Large\r\nContent-Length: 0\r\nConnection: close\r\n\r\n";
      oversized++;  // before the answer: who has read the 431 sees it counted
      [[maybe_unused]] const ssize_t w = ::send(c->fd, k431, sizeof k431 - 1, MSG_NOSIGNAL);
      close_conn(*c);
      return true;
    }
    return false;
  }

  void poll_loop() {
    std::vector<std::unique_ptr<Conn>> waiting;
    std::vector<pollfd> fds;
    for (;;) {
      {
        std::lock_guard lock(mu);
        if (stopping) break;
        for (auto& c : handback) waiting.push_back(std::move(c));
        handback.clear();
      }
      // Pipelined requests already buffered go straight back to a worker.
      for (auto& c : waiting)
        if (has_head(*c)) to_workers(std::move(c));
      std::erase_if(waiting, [](const auto& c) { return !c; });

      fds.assign({{wake[0], POLLIN, 0}, {listen_fd, POLLIN, 0}});
      Clock::time_point next = Clock::now() + std::chrono::seconds(1);
      for (const auto& c : waiting) {
        fds.push_back({c->fd, POLLIN, 0});
        next = std::min(next, c->deadline);
      }
      const int r = ::poll(fds.data(), fds.size(), ms_until(next));
      if (r < 0 && errno != EINTR) break;
      if (fds[0].revents & POLLIN) {
        char drain[64];
        while (::read(wake[0], drain, sizeof drain) > 0) {
        }
      }
      const std::size_t n_before = waiting.size();
      for (std::size_t i = 0; i < n_before; ++i)
        if (fds[i + 2].revents != 0 && receive(waiting[i])) waiting[i].reset();
      const auto now = Clock::now();
      for (auto& c : waiting)
        if (c && c->deadline <= now) {
          timed_out++;
          close_conn(*c);
          c.reset();
        }
      std::erase_if(waiting, [](const auto& c) { return !c; });
      if (fds[1].revents & POLLIN) accept_all(waiting);
    }
    for (auto& c : waiting) close_conn(*c);
  }

  void serve(std::unique_ptr<Conn> c) {
    const auto now = Clock::now();
    ConnStream strm(*c, now + seconds(lim.idle_timeout_s), now + seconds(lim.write_timeout_s));
    const bool last = c->requests + 1 >= lim.keep_alive_max_requests;
    bool closed = false;
    c->close_after = false;
    t_current = c.get();
    const bool ok = router.answer(strm, last, closed);
    t_current = nullptr;
    requests++;
    c->requests++;
    if (!ok || closed || last || c->close_after) {
      close_conn(*c);
      return;
    }
    c->buf.erase(0, c->pos);
    c->pos = 0;
    c->deadline = Clock::now() + seconds(lim.idle_timeout_s);
    {
      std::lock_guard lock(mu);
      if (stopping) {
        close_conn(*c);
        return;
      }
      handback.push_back(std::move(c));
    }
    poke();
  }

  void work() {
    for (;;) {
      std::unique_ptr<Conn> c;
      {
        std::unique_lock lock(mu);
        cv.wait(lock, [&] { return stopping || !ready.empty(); });
        if (stopping) return;
        c = std::move(ready.front());
        ready.pop_front();
      }
      serve(std::move(c));
    }
  }
};

HttpConnections::HttpConnections(HttpRouter& router, HttpConnectionLimits limits)
    : impl_(std::make_unique<Impl>(router, limits)) {}

HttpConnections::~HttpConnections() { stop(); }

void HttpConnections::close_after_response() {
  if (t_current != nullptr) t_current->close_after = true;
}

Result<int> HttpConnections::start(const std::string& address, int port) {
  auto fail = [&](const std::string& m) {
    if (impl_->listen_fd >= 0) ::close(impl_->listen_fd);
    impl_->listen_fd = -1;
    return Error{m};
  };
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* res = nullptr;
  const std::string service = std::to_string(port);
  if (const int e = ::getaddrinfo(address.c_str(), service.c_str(), &hints, &res); e != 0)
    return fail("cannot resolve " + address + ": " + ::gai_strerror(e));
  std::string err = "no address";
  for (addrinfo* ai = res; ai != nullptr && impl_->listen_fd < 0; ai = ai->ai_next) {
    const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, ai->ai_protocol);
    if (fd < 0) continue;
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    if (::bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && ::listen(fd, 128) == 0) {
      impl_->listen_fd = fd;
    } else {
      err = std::strerror(errno);
      ::close(fd);
    }
  }
  ::freeaddrinfo(res);
  if (impl_->listen_fd < 0) return fail("cannot bind " + address + ":" + service + ": " + err);
  std::string ip;
  int bound = -1;
  endpoint(impl_->listen_fd, false, ip, bound);
  if (bound <= 0) return fail("cannot read the bound port of " + address);
  if (::pipe2(impl_->wake, O_CLOEXEC | O_NONBLOCK) != 0) return fail("cannot create a pipe");
  impl_->poller = std::thread([im = impl_.get()] { im->poll_loop(); });
  for (std::size_t i = 0; i < impl_->lim.threads; ++i)
    impl_->workers.emplace_back([im = impl_.get()] { im->work(); });
  return bound;
}

void HttpConnections::stop() {
  Impl& im = *impl_;
  {
    std::lock_guard lock(im.mu);
    if (im.stopping) return;
    im.stopping = true;
  }
  im.cv.notify_all();
  if (im.wake[1] >= 0) im.poke();
  if (im.poller.joinable()) im.poller.join();
  for (auto& t : im.workers) t.join();
  im.workers.clear();
  for (auto& c : im.ready) im.close_conn(*c);
  for (auto& c : im.handback) im.close_conn(*c);
  im.ready.clear();
  im.handback.clear();
  for (int* fd : {&im.listen_fd, &im.wake[0], &im.wake[1]})
    if (*fd >= 0) {
      ::close(*fd);
      *fd = -1;
    }
}

HttpConnectionStats HttpConnections::stats() const {
  const Impl& im = *impl_;
  return {im.accepted.load(), im.refused.load(), im.timed_out.load(), im.oversized.load(), im.requests.load(),
          im.open.load()};
}

}  // namespace terraloc::service
