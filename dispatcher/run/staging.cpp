#include "dispatcher/run/staging.h"

#include "dispatcher/core/clock.h"
#include "dispatcher/core/errors.h"
#include "dispatcher/run/journal.h"
#include "dispatcher/run/render_run.h"
#include "dispatcher/run/worker.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <sstream>

namespace dispatcher {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error(p.string() + ": cannot read it");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(p.string() + ": cannot read it");
  return bytes;
}

std::string hash_of(const std::vector<std::uint8_t>& bytes) {
  return fmt::format("{:016x}", fnv1a(bytes.data(), bytes.size()));
}

// A unique name beside `path`, for writing there and renaming into place.
fs::path beside(const fs::path& path) {
  return path.string() + fmt::format(".tmp{}", static_cast<long>(getpid()));
}

}  // namespace

std::string Manifest::id() const {
  const std::string text = encode();
  return fmt::format("{:016x}", fnv1a(text.data(), text.size()));
}

std::string Manifest::encode() const {
  json list = json::array();
  for (const auto& f : files) list.push_back({f.path.string(), f.size, f.hash});
  return list.dump();
}

Manifest Manifest::decode(const std::string& text) {
  Manifest m;
  try {
    const json list = json::parse(text);
    if (!list.is_array()) throw Error("staging: a damaged list of files (not a list)");
    for (const auto& f : list) {
      if (!f.is_array() || f.size() != 3 || !f[0].is_string() || !f[1].is_number_unsigned() ||
          !f[2].is_string())
        throw Error(
            fmt::format("staging: a damaged list of files (entry {} is not [path, size, "
                        "hash])",
                        m.files.size() + 1));
      m.files.push_back(
          {f[0].get<std::string>(), f[1].get<std::uint64_t>(), f[2].get<std::string>()});
    }
  } catch (const json::exception& e) {
    throw Error(std::string("staging: a damaged list of files (") + e.what() + ")");
  }
  return m;
}

Manifest make_manifest(const std::vector<fs::path>& files) {
  Manifest m;
  std::set<fs::path> seen;
  for (const fs::path& f : files) {
    const fs::path path = fs::absolute(f).lexically_normal();
    if (!seen.insert(path).second) continue;
    const auto bytes = read_bytes(path);
    m.files.push_back({path, bytes.size(), hash_of(bytes)});
  }
  return m;
}

StageStore::StageStore(fs::path root) : root_(std::move(root)) {
  std::error_code ec;
  fs::create_directories(root_, ec);
  struct stat st {};
  if (::stat(root_.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw Error(root_.string() + ": cannot make the staging directory");
  if (st.st_uid != geteuid())
    throw Error(root_.string() + ": the staging directory belongs to another user");
  if (::chmod(root_.c_str(), 0700) != 0)
    throw Error(root_.string() + ": cannot make the staging directory private");
  fs::create_directories(root_ / "objects", ec);
  fs::create_directories(root_ / "jobs", ec);
}

fs::path StageStore::default_root() {
  const char* tmp = std::getenv("TMPDIR");
  return fs::path(tmp && *tmp ? tmp : "/tmp") / fmt::format("dispatcher-stage-{}", geteuid());
}

fs::path StageStore::object(const StagedFile& file) const {
  return root_ / "objects" / fmt::format("{}-{}", file.size, file.hash);
}

std::vector<std::size_t> StageStore::missing(const Manifest& m) const {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < m.files.size(); ++i) {
    const fs::path obj = object(m.files[i]);
    std::error_code ec;
    bool have = fs::is_regular_file(obj, ec) && fs::file_size(obj, ec) == m.files[i].size;
    if (have) try {  // an object damaged since it was stored is sent again
        have = hash_of(read_bytes(obj)) == m.files[i].hash;
      } catch (const Error&) {
        have = false;
      }
    if (!have) out.push_back(i);
  }
  return out;
}

void StageStore::put(const StagedFile& file, const std::vector<std::uint8_t>& bytes) const {
  if (bytes.size() != file.size || hash_of(bytes) != file.hash)
    throw Error(file.path.string() +
                ": the copy that arrived differs from the original "
                "(changed while it was sent?)");
  const fs::path obj = object(file), tmp = beside(obj);
  {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!out) throw Error(tmp.string() + ": cannot write the staged copy");
  }
  fs::rename(tmp, obj);
}

void StageStore::link(const Manifest& m) const {
  for (const auto& f : m.files) {
    const fs::path to = staged(m, f.path), tmp = beside(to);
    std::error_code ec;
    if (fs::equivalent(to, object(f), ec)) continue;  // linked by an earlier run
    fs::create_directories(to.parent_path());
    fs::remove(tmp, ec);
    fs::create_hard_link(object(f), tmp, ec);
    if (ec) fs::copy_file(object(f), tmp, fs::copy_options::overwrite_existing);
    fs::rename(tmp, to);
    fs::remove(tmp, ec);  // a rename onto another link of the same file leaves it
  }
}

fs::path StageStore::staged(const Manifest& m, const fs::path& original) const {
  return root_ / "jobs" / m.id() / original.relative_path();
}

std::string stage_scene(fs::path& input, std::vector<Setting>& settings, const Communicator& comm,
                        StageReport& report) {
  if (comm.size() == 1) return {};
  const double started = now_seconds();
  // Rank 0 reads the job: where its input and scene are, and whether to stage.
  Job job;
  std::vector<std::string> paths(3);  // stage mode, input, scene
  if (comm.rank() == 0) try {
      job = load_job(input, settings);
      paths = {std::to_string(int(job.stage)), fs::absolute(input).lexically_normal().string(),
               fs::absolute(job.scene).lexically_normal().string()};
    } catch (const std::exception&) {  // the load step that follows says what is wrong
    }
  for (auto& p : paths) comm.broadcast(p);
  if (paths[0].empty()) return {};
  const auto mode = StageMode(std::stoi(paths[0]));
  const fs::path original_input = paths[1], original_scene = paths[2];

  // Every rank: can it read them? One rank per host receives for the host.
  std::string unreadable;
  for (const fs::path& p : {original_input, original_scene})
    if (unreadable.empty() && ::access(p.c_str(), R_OK) != 0) unreadable = p.string();
  const int first = comm.first_rank_on_this_host();
  const std::vector<std::string> said =
      comm.gather(fmt::format("{}\n{}\n{}", first, host_name(), unreadable));

  std::string error;
  std::vector<int> receivers;
  if (comm.rank() == 0) {
    std::set<int> hosts;
    for (int r = 0; r < int(said.size()); ++r) {
      std::istringstream in(said[r]);
      std::string first_text, host, path;
      std::getline(in, first_text), std::getline(in, host), std::getline(in, path);
      const int host_first = std::stoi(first_text);
      const bool needs = mode == StageMode::Always ? host_first != 0 : !path.empty();
      if (!needs || !error.empty()) continue;
      if (mode == StageMode::Never || host_first == 0)
        error = fmt::format("rank {} on host {} cannot read {}; {}", r, host, path,
                            host_first == 0 ? "it shares rank 0's host, which can: give both the "
                                              "same view of the file system"
                                            : "use --stage or a shared file system");
      hosts.insert(host_first);
    }
    receivers.assign(hosts.begin(), hosts.end());
  }
  comm.broadcast(error);
  if (!error.empty()) return error;
  comm.broadcast(receivers);
  if (receivers.empty()) return {};

  // Rank 0: the files the engine says the scene reads, and the job file.
  std::string manifest_text;
  if (comm.rank() == 0) try {
      std::vector<fs::path> files = make_engine(job.engine)->scene_files(engine_job(job, 1));
      files.push_back(original_scene);
      if (original_input != original_scene) files.push_back(original_input);
      manifest_text = make_manifest(files).encode();
    } catch (const std::exception& e) {
      error = fmt::format("staging {}: {}", original_scene.string(), e.what());
    }
  comm.broadcast(error);
  if (!error.empty()) return error;
  comm.broadcast(manifest_text);
  const Manifest manifest = Manifest::decode(manifest_text);

  // Each receiving host says what it lacks; rank 0 sends just that.
  const bool receiving =
      std::find(receivers.begin(), receivers.end(), comm.rank()) != receivers.end();
  std::optional<StageStore> store;
  std::string lacks;
  if (receiving) try {
      store.emplace(StageStore::default_root());
      for (std::size_t i : store->missing(manifest)) lacks += std::to_string(i) + "\n";
    } catch (const std::exception& e) {
      error = e.what();
      lacks.clear();
    }
  const std::vector<std::string> lacking = comm.gather(lacks);
  if (comm.rank() == 0) {
    for (int r : receivers) {
      std::istringstream in(lacking[r]);
      int sent = 0;
      for (std::string i; std::getline(in, i); ++sent) {
        std::vector<std::uint8_t> bytes;
        try {
          bytes = read_bytes(manifest.files.at(std::stoul(i)).path);
        } catch (const std::exception&) {  // the host finds the hash wrong and says so
        }
        report.sent_bytes += bytes.size();
        comm.send(r, bytes);
      }
      report.files_kept += int(manifest.files.size()) - sent;
    }
  } else if (receiving) {
    std::istringstream in(lacks);
    for (std::string i; std::getline(in, i);) {
      const auto bytes = comm.receive_from(0);  // every piece is taken, also after a failure
      if (error.empty()) try {
          store->put(manifest.files.at(std::stoul(i)), bytes);
        } catch (const std::exception& e) {
          error = e.what();
        }
    }
    if (error.empty()) try {
        store->link(manifest);
      } catch (const std::exception& e) {
        error = e.what();
      }
  }
  error = rank_error(comm, error.empty() ? "" : "staging: " + error);
  if (!error.empty()) return error;

  // The ranks of a receiving host load the job from the copy.
  if (std::find(receivers.begin(), receivers.end(), first) != receivers.end()) {
    const StageStore here(StageStore::default_root());
    input = here.staged(manifest, original_input);
    settings.push_back({"scene", here.staged(manifest, original_scene).string(),
                        "staged copy of " + original_scene.string()});
  }
  if (comm.rank() == 0) {
    report.staged = true;
    report.hosts = int(receivers.size());
    report.files = int(manifest.files.size());
    for (const auto& f : manifest.files) report.scene_bytes += f.size;
    report.seconds = now_seconds() - started;
  }
  return {};
}

}  // namespace dispatcher
