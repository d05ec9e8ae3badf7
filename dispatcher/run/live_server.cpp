#include "dispatcher/run/live_server.h"

#include "dispatcher/core/errors.h"

#include <fmt/format.h>

#include <httplib.h>

#include <chrono>

namespace dispatcher {

LiveServer::LiveServer(LiveView& view, const std::string& host, int port)
    : view_(view), host_(host), server_(std::make_unique<httplib::Server>()) {
  auto& s = *server_;
  // Two threads are plenty for a few pages; they sleep between requests.
  s.new_task_queue = [] { return new httplib::ThreadPool(2); };
  // The library's default, SO_REUSEPORT, would let a second render take the same port and
  // share its requests; SO_REUSEADDR alone refuses that.
  s.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  s.set_keep_alive_max_count(1000);
  s.set_keep_alive_timeout(1);  // the page asks four times a second; the job's end waits no longer
  s.set_read_timeout(5, 0);
  s.Get("/", [page = live_page()](const httplib::Request&, httplib::Response& res) {
    res.set_content(page, "text/html; charset=utf-8");
  });
  s.Get("/status", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(view_.status_json(), "application/json");
  });
  s.Get("/frame.png", [this](const httplib::Request& req, httplib::Response& res) {
    std::string png;
    try {
      png = view_.frame_png(std::stoi(req.get_param_value("frame")));
    } catch (const std::exception&) {
    }
    if (png.empty()) {
      res.status = 404;
      res.set_content("no such frame in this job\n", "text/plain");
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(png, "image/png");
  });
  // Read-only: nothing may change the render from here.
  auto refuse = [](const httplib::Request&, httplib::Response& res) {
    res.status = 405;
    res.set_header("Allow", "GET, HEAD");
    res.set_content("this page is read-only\n", "text/plain");
  };
  s.Post(".*", refuse);
  s.Put(".*", refuse);
  s.Patch(".*", refuse);
  s.Delete(".*", refuse);

  if (port == 0)
    port_ = s.bind_to_any_port(host);
  else
    port_ = s.bind_to_port(host, port) ? port : -1;
  if (port_ <= 0)
    throw Error(
        fmt::format("key 'serve': cannot listen on {}:{} (the port is taken, or the address is "
                    "not one of this host's); give another port, or 0 for any free one",
                    host, port));
  thread_ = std::thread([this] {
    server_->listen_after_bind();
    stopped_ = true;
  });
  // Serving before the address is printed, and before stop() could miss a loop not yet begun.
  while (!server_->is_running() && !stopped_)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

LiveServer::~LiveServer() {
  server_->stop();
  if (thread_.joinable()) thread_.join();
}

std::string LiveServer::url() const {
  const bool v6 = host_.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + host_ + "]" : host_) + ":" + std::to_string(port_) + "/";
}

}  // namespace dispatcher
