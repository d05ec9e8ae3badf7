#include "adapters/blender/blender_process.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>

namespace dispatcher::blender {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kChildFd = 3;  // the worker's end of the socket, as Blender sees it

// Moves `fd` to a number of 10 or more, close-on-exec: handing it to the child with dup2 then
// never lands on itself (which would keep close-on-exec set) nor on a number handed out before.
int out_of_the_way(int fd) {
  if (fd < 0) return fd;
  int moved = fcntl(fd, F_DUPFD_CLOEXEC, 10);
  close(fd);
  return moved;
}

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// Lines of `file` that start with Blender's report prefix "Error:". A Python traceback that
// follows "Error: Python: Traceback" is shortened to its exception and where it was raised.
void error_lines(const fs::path& file, std::deque<std::string>& out) {
  std::ifstream in(file);
  auto add = [&](std::string line) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (std::find(out.begin(), out.end(), line) != out.end()) return;
    out.push_back(line);
    if (out.size() > 4) out.pop_front();
  };
  std::string line;
  while (std::getline(in, line)) {
    auto start = line.find_first_not_of(" \t");
    if (start == std::string::npos || line.compare(start, 6, "Error:") != 0) continue;
    line = line.substr(start);
    if (line.find("Traceback (most recent call last)") == std::string::npos) {
      add(line);
      continue;
    }
    std::string where;  // the innermost "File ..., line N" of the traceback
    while (std::getline(in, line) && !line.empty() && (line[0] == ' ' || line[0] == '\t'))
      if (auto f = line.find("File \""); f != std::string::npos) where = line.substr(f);
    add("Error: Python: " + line + (where.empty() ? "" : " (" + where + ")"));
  }
}

std::string describe_exit(int status) {
  if (status == 3) return "stopped on a Python exception in the worker script";
  if (status > 128) return fmt::format("was killed by signal {}", status - 128);
  return fmt::format("exited with status {}", status);
}

}  // namespace

std::vector<std::string> blender_arguments(const Launch& l, int child_fd) {
  return {"blender", "-b", "-noaudio",
          // The user's preferences and add-ons differ from host to host; renders must not.
          "--factory-startup",
          // Some builds (Debian's) already default to -Y; say it either way.
          l.trust_scene ? "-y" : "-Y",
          // Before --python, so that it applies to the worker script.
          "--python-exit-code", "3", "-t", std::to_string(l.threads),
          l.blend.string(),  // after the options above, before --python: arguments run in order
          "--python", l.script.string(), "--", "--fd", std::to_string(child_fd)};
}

BlenderProcess::BlenderProcess(const Launch& launch)
    : out_(launch.logs / "blender.out"), err_(launch.logs / "blender.err") {
  int sv[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    throw Error(std::string("blender: cannot make a socket pair: ") + std::strerror(errno));
  fd_ = sv[0];
  int child = out_of_the_way(sv[1]);
  if (child < 0) {
    close(fd_);
    throw Error(std::string("blender: cannot pass a socket: ") + std::strerror(errno));
  }
  // Logs opened for appending, so that they can be emptied between requests while Blender
  // keeps writing (Cycles prints a few kB per render: a long job would fill the disk).
  const int flags = O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC;
  int out = out_of_the_way(open(out_.c_str(), flags, 0600));
  int err = out_of_the_way(open(err_.c_str(), flags, 0600));
  auto close_all = [&] {
    for (int fd : {child, out, err})
      if (fd >= 0) close(fd);
  };
  if (out < 0 || err < 0) {
    close_all();
    close(fd_);
    throw Error("blender: cannot write its log in " + launch.logs.string() + ": " +
                std::strerror(errno));
  }
  ProcessSpec spec;
  spec.argv = blender_arguments(launch, kChildFd);
  spec.fds = {{out, 1}, {err, 2}, {child, kChildFd}};
  spec.memory_limit = launch.memory_limit;
  // Blender's own temporary files (and crash reports) land in our directory and go with it.
  spec.env["TMPDIR"] = launch.logs.string();
  try {
    process_ = Process(spec);
  } catch (...) {
    close_all();
    close(fd_);
    throw;
  }
  close_all();  // only Blender holds them now: its exit reads as end of file on our end
}

void BlenderProcess::forget_output() {
  std::error_code ec;
  fs::resize_file(out_, 0, ec);
  fs::resize_file(err_, 0, ec);
}

BlenderProcess::~BlenderProcess() {
  if (process_.running()) {
    static const char quit[] = "{\"op\": \"quit\"}\n";
    if (send(fd_, quit, sizeof quit - 1, MSG_NOSIGNAL) > 0) process_.wait(5.0);
  }
  process_.kill();
  close(fd_);
}

json BlenderProcess::request(const json& req, double timeout) {
  std::string line = req.dump() + "\n";
  for (size_t sent = 0; sent < line.size();) {
    ssize_t n = send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);  // no SIGPIPE
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) gone("before it took the request");
    sent += size_t(n);
  }
  std::string answer = read_line(timeout);
  try {
    return json::parse(answer);
  } catch (const json::exception&) {
    throw Error("blender: the worker script answered something that is not JSON: " +
                answer.substr(0, 200));
  }
}

std::string BlenderProcess::read_line(double timeout) {
  const double deadline = now() + timeout;
  char chunk[65536];
  for (;;) {
    if (auto nl = buffer_.find('\n'); nl != std::string::npos) {
      std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      return line;
    }
    int slice = 100;  // ms: also look at the process now and then
    if (timeout > 0) {
      double left = deadline - now();
      if (left <= 0) {
        process_.kill();  // the whole group
        char limit[32];
        std::snprintf(limit, sizeof limit, "%g", timeout);
        throw BlenderTimeout(std::string("blender did not finish within ") + limit +
                             " s (bucket_timeout) and was killed");
      }
      slice = std::min(slice, int(left * 1000) + 1);
    }
    pollfd p{fd_, POLLIN, 0};
    int r = poll(&p, 1, slice);
    if (r < 0 && errno != EINTR) gone("while waiting for its answer");
    if (r > 0) {
      ssize_t n = read(fd_, chunk, sizeof chunk);
      if (n > 0)
        buffer_.append(chunk, size_t(n));
      else if (n == 0 || errno != EINTR)
        gone("before it answered");
    } else if (!process_.running()) {
      gone("before it answered");
    }
  }
}

void BlenderProcess::gone(const std::string& doing) {
  auto status = process_.wait(5.0);  // it is closing down: collect how it ended
  if (process_.out_of_memory())
    throw BlenderGone(fmt::format("blender: {} ({})", process_.out_of_memory_message(), doing));
  std::string how = status ? describe_exit(*status) : "stopped answering";
  std::string said = what_blender_said();
  throw BlenderGone("blender " + how + " " + doing + (said.empty() ? "" : ": " + said));
}

std::string BlenderProcess::what_blender_said() const {
  std::deque<std::string> lines;
  error_lines(out_, lines);
  error_lines(err_, lines);
  std::string s;
  for (auto& l : lines) s += (s.empty() ? "" : "; ") + l;
  if (s.empty()) s = tail_of_file(err_, 6);
  if (s.empty()) s = tail_of_file(out_, 3);
  return s;
}

}  // namespace dispatcher::blender
