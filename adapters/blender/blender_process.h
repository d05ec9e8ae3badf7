// One running `blender` with our worker script, and the conversation with it: JSON requests
// and answers, one per line, over a socket pair handed to Blender as a file descriptor. Its
// stdout and stderr go to files, read only to quote Blender's own error lines in messages.
#pragma once

#include "adapters/engine.h"
#include "adapters/process/process.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace dispatcher::blender {

struct Launch {
  std::filesystem::path blend;   // the .blend to load
  std::filesystem::path script;  // worker.py
  std::filesystem::path logs;    // directory for blender.out / blender.err
  int threads = 1;
  bool trust_scene = false;        // let the file's scripts and drivers run (the user's decision)
  std::uint64_t memory_limit = 0;  // bytes Blender may hold resident (0: no limit)
};

// The argument vector for `launch`, with the worker's end of the socket on `child_fd`.
std::vector<std::string> blender_arguments(const Launch& launch, int child_fd);

// Blender exited, or closed its end, before answering.
class BlenderGone : public Error {
public:
  using Error::Error;
};

// Blender did not answer within the time allowed; it has been killed (its whole group).
class BlenderTimeout : public Error {
public:
  using Error::Error;
};

class BlenderProcess {
public:
  explicit BlenderProcess(const Launch& launch);  // starts it; throws Error
  ~BlenderProcess();                              // asks it to quit, kills it if it lingers
  BlenderProcess(const BlenderProcess&) = delete;
  BlenderProcess& operator=(const BlenderProcess&) = delete;

  // Sends one request and waits for its answer (timeout seconds, 0: no limit). Throws
  // BlenderGone or BlenderTimeout; an answer {"error": ...} is returned as it is.
  nlohmann::json request(const nlohmann::json& req, double timeout = 0);

  // Empties Blender's logs (between requests), so that they hold what it said since.
  void forget_output();

  bool running() { return process_.running(); }
  pid_t pid() const { return process_.pid(); }

  // What Blender said about a failure: its "Error:" lines, else the end of its stderr.
  std::string what_blender_said() const;

private:
  std::string read_line(double timeout);
  [[noreturn]] void gone(const std::string& doing);

  std::filesystem::path out_, err_;
  Process process_;
  int fd_ = -1;         // our end of the socket pair
  std::string buffer_;  // bytes read past the last answer
};

}  // namespace dispatcher::blender
