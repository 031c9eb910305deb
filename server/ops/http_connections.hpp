// Connection handling in front of the cpp-httplib router: one poll thread
// holds every connection until a complete request head has arrived, so idle
// or slow sockets cost a file descriptor and a small buffer, never a worker;
// a fixed worker pool answers complete requests; the number of open
// connections is capped (the excess is closed at once and counted).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include <httplib.h>

#include "core/status.hpp"
#include "ops/ops_http.hpp"

namespace terraloc::service {

/// The cpp-httplib server used as a router only: its handlers answer one
/// request read from a Stream (never listened on).
class HttpRouter : public httplib::Server {
 public:
  bool answer(httplib::Stream& strm, bool close_connection, bool& connection_closed) {
    return process_request(strm, close_connection, connection_closed, nullptr);
  }
};

class HttpConnections {
 public:
  /// `router` (its handlers) must outlive this object.
  HttpConnections(HttpRouter& router, HttpConnectionLimits limits);
  /// Ask the connection being answered on this thread to close after its
  /// response (a handler answering without reading the request body).
  static void close_after_response();
  ~HttpConnections();
  HttpConnections(const HttpConnections&) = delete;
  HttpConnections& operator=(const HttpConnections&) = delete;

  /// Binds address:port (0: any free port) and starts the poll thread and
  /// the workers; the bound port, or the reason it could not.
  Result<int> start(const std::string& address, int port);
  /// Closes the listening socket and every connection; joins the threads.
  void stop();
  HttpConnectionStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terraloc::service
