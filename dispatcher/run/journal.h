// The journal: every accepted bucket (its whole result message, with a checksum) appended to
// a file beside the output before it counts, flushed to disk at least once a second, and
// removed once every frame is written. `--resume` reads it back, so a job whose master, ranks
// or hosts died loses nothing that was finished.
//
// File: a header record (the job's identity as JSON: scene contents hash, settings, engine),
// then records [kind u8][size u64][payload][FNV-1a 64 of the payload]. A torn last record (the
// master killed mid-write) is dropped on reading, and that bucket is rendered again.
#pragma once

#include "dispatcher/run/job.h"
#include "dispatcher/run/link.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <vector>

namespace dispatcher {

// What identifies a job for its journal: the contents of the scene and the files it includes,
// the settings that change pixels, the engine and this build.
nlohmann::json job_identity(const Job& job);

// 64-bit FNV-1a.
std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t h = 0xcbf29ce484222325ull);

class Journal {
public:
  struct Contents {
    nlohmann::json identity;
    std::vector<Message> results;  // accepted buckets, in the order they were accepted
    std::vector<int> frames_written;
    std::size_t good_bytes = 0;  // up to the last whole record
    bool torn = false;           // a partial or corrupt record followed
  };
  // Reads a journal; throws Error when it is not one.
  static Contents read(const std::filesystem::path& path);
  // The same from the file's bytes; `name` is the file in messages.
  static Contents parse(const std::string& bytes, const std::string& name);

  // Opens `path` for appending after `keep` good bytes of an earlier run (0: a new journal with
  // `identity` as its header). Throws Error.
  Journal(const std::filesystem::path& path, const nlohmann::json& identity, std::size_t keep);
  ~Journal();
  Journal(const Journal&) = delete;

  void append(const Message& result);  // throws Error (disk full): the bucket does not count
  void frame_written(int frame);
  // fsync when a second has passed since the last one (the master calls it when idle).
  void tick(double now);
  void sync();
  void remove();  // the job is done
  const std::filesystem::path& path() const { return path_; }
  double seconds() const { return seconds_; }
  int appended() const {
    return appended_;
  }  // results written by this run  // spent writing and flushing, for the report

private:
  void write_record(std::uint8_t kind, const std::vector<std::uint8_t>& payload);
  std::filesystem::path path_;
  int fd_ = -1;
  double last_sync_ = 0;
  bool dirty_ = false;
  double seconds_ = 0;
  int appended_ = 0;
};

// What differs between two identities, for the user ("settings.spp: 16 -> 64"), or empty.
std::string identity_difference(const nlohmann::json& was, const nlohmann::json& now);

}  // namespace dispatcher
