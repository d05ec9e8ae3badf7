// --serve: a read-only HTTP server on the master, on threads of its own, that shows a render
// while it runs: the page (/), the state as JSON (/status), and each frame's preview
// (/frame.png?frame=N). It reads what the master publishes through LiveView and nothing else;
// no request changes anything.
#pragma once

#include "dispatcher/run/live_view.h"

#include <atomic>
#include <memory>
#include <string>
#include <thread>

namespace httplib {
class Server;
}

namespace dispatcher {

class LiveServer {
public:
  // Binds host:port (port 0: any free port) and starts serving. Throws Error naming the
  // address when it cannot bind.
  LiveServer(LiveView& view, const std::string& host, int port);
  ~LiveServer();
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  int port() const { return port_; }
  std::string url() const;

private:
  LiveView& view_;
  std::string host_;
  int port_ = 0;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  std::atomic<bool> stopped_{false};  // the listening loop has returned
};

// The live page: self-contained HTML (its script and style inline), reading /status.
std::string live_page();

}  // namespace dispatcher
