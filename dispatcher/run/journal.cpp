#include "dispatcher/run/journal.h"

#include "dispatcher/core/clock.h"
#include "dispatcher/core/errors.h"
#include "dispatcher/run/wire.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using nlohmann::json;

namespace dispatcher {

namespace {

constexpr std::uint8_t kHeader = 'H', kResult = 'R', kFrame = 'F';
constexpr char kMagic[8] = {'D', 'S', 'P', 'J', 'R', 'N', 'L', '1'};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string hex(std::uint64_t h) { return fmt::format("{:016x}", h); }

// The scene and, for POV-Ray scenes, every file it names with #include (found as POV-Ray
// finds them: beside the scene, then in its include directory), by contents.
void hash_scene(const fs::path& file, json& files, std::set<fs::path>& seen, int depth) {
  if (depth > 64 || !seen.insert(file).second) return;
  const std::string text = slurp(file);
  files[file.string()] = hex(fnv1a(text.data(), text.size()));
  const std::string ext = file.extension().string();
  if (ext != ".pov" && ext != ".inc") return;
  static const std::regex include(R"re(#\s*include\s*"([^"]+)")re");
  for (std::sregex_iterator it(text.begin(), text.end(), include), end; it != end; ++it) {
    const fs::path name = (*it)[1].str();
    for (const fs::path& dir : {file.parent_path(), fs::path("/usr/share/povray-3.7/include")})
      if (fs::is_regular_file(dir / name)) {
        hash_scene(dir / name, files, seen, depth + 1);
        break;
      }
  }
}

std::string option_text(const OptionValue& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::string>)
          return x;
        else if constexpr (std::is_same_v<T, bool>)
          return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
          std::string s;
          for (auto& e : x) s += (s.empty() ? "" : ",") + e;
          return s;
        } else
          return fmt::format("{}", x);
      },
      v);
}

void flatten(const json& j, const std::string& prefix, std::map<std::string, std::string>& out) {
  if (j.is_object()) {
    for (auto& [k, v] : j.items()) flatten(v, prefix.empty() ? k : prefix + "." + k, out);
  } else {
    out[prefix] = j.dump();
  }
}

}  // namespace

std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

json job_identity(const Job& job) {
  json files = json::object();
  std::set<fs::path> seen;
  hash_scene(fs::absolute(job.scene), files, seen, 0);
  json options = json::object();
  for (auto& [k, v] : job.engine_options.values) options[k] = option_text(v);
  json frames = json::array();
  for (int f : job.frames) frames.push_back(f);
  return {{"engine", job.engine},
          {"wire_version", kWireVersion},
          {"files", files},
          {"settings",
           {{"width", job.width},
            {"height", job.height},
            {"spp", job.spp},
            {"seed", job.seed},
            {"bucket", to_string(job.bucket)},
            {"bucket_size", job.effective_bucket_size()},
            {"frames", frames},
            {"output", fs::absolute(job.output).string()},
            {"engine_options", options}}}};
}

std::string identity_difference(const json& was, const json& now) {
  std::map<std::string, std::string> a, b;
  flatten(was, "", a);
  flatten(now, "", b);
  std::vector<std::string> diffs;
  for (auto& [k, v] : b) {
    auto it = a.find(k);
    if (it == a.end())
      diffs.push_back(fmt::format("{}: (none) -> {}", k, v));
    else if (it->second != v)
      diffs.push_back(fmt::format("{}: {} -> {}", k, it->second, v));
  }
  for (auto& [k, v] : a)
    if (!b.count(k)) diffs.push_back(fmt::format("{}: {} -> (none)", k, v));
  for (auto& d : diffs) {  // files are named by their hash: say "contents changed"
    if (d.rfind("files.", 0) == 0 && d.find("(none)") == std::string::npos)
      d = d.substr(6, d.find(':') - 6) + ": its contents changed";
  }
  std::string out;
  for (size_t i = 0; i < diffs.size() && i < 5; ++i) out += (i ? "; " : "") + diffs[i];
  if (diffs.size() > 5) out += fmt::format("; and {} more", diffs.size() - 5);
  return out;
}

Journal::Contents Journal::read(const fs::path& path) { return parse(slurp(path), path.string()); }

Journal::Contents Journal::parse(const std::string& data, const std::string& name) {
  Contents c;
  if (data.size() < sizeof kMagic || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0)
    throw Error(name + ": not a dispatcher journal");
  std::size_t at = sizeof kMagic;
  c.good_bytes = at;
  bool header = false;
  while (at < data.size()) {
    const std::size_t head = 1 + 8;
    if (data.size() - at < head) break;
    const std::uint8_t kind = std::uint8_t(data[at]);
    std::uint64_t size = 0;
    std::memcpy(&size, data.data() + at + 1, 8);
    if (size > data.size() - at - head || data.size() - at - head - size < 8) break;
    const auto* payload = reinterpret_cast<const std::uint8_t*>(data.data() + at + head);
    std::uint64_t sum = 0;
    std::memcpy(&sum, payload + size, 8);
    if (sum != fnv1a(payload, size)) break;
    try {
      if (kind == kHeader) {
        c.identity = json::parse(std::string(reinterpret_cast<const char*>(payload), size));
        header = true;
      } else if (kind == kResult) {
        c.results.push_back(decode_message(payload, size, -1));
      } else if (kind == kFrame && size == 4) {
        std::int32_t f = 0;
        std::memcpy(&f, payload, 4);
        c.frames_written.push_back(f);
      } else {
        break;
      }
    } catch (const std::exception&) {
      break;
    }
    at += head + size + 8;
    c.good_bytes = at;
  }
  c.torn = c.good_bytes < data.size();
  if (!header) throw Error(name + ": a journal without its header (cut short)");
  return c;
}

Journal::Journal(const fs::path& path, const json& identity, std::size_t keep) : path_(path) {
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path());
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (keep ? 0 : O_TRUNC), 0644);
  if (fd_ < 0)
    throw Error(
        fmt::format("{}: cannot open the journal: {}", path.string(), std::strerror(errno)));
  if (keep) {  // drop a torn tail, append after the last whole record
    if (::ftruncate(fd_, off_t(keep)) != 0 || ::lseek(fd_, 0, SEEK_END) < 0)
      throw Error(fmt::format("{}: cannot cut the journal's torn tail: {}", path.string(),
                              std::strerror(errno)));
  } else {
    if (::write(fd_, kMagic, sizeof kMagic) != ssize_t(sizeof kMagic))
      throw Error(
          fmt::format("{}: cannot write the journal: {}", path.string(), std::strerror(errno)));
    const std::string text = identity.dump();
    write_record(kHeader, {text.begin(), text.end()});
    sync();
  }
  last_sync_ = now_seconds();
}

Journal::~Journal() {
  if (fd_ >= 0) {
    if (dirty_) ::fsync(fd_);
    ::close(fd_);
  }
}

void Journal::write_record(std::uint8_t kind, const std::vector<std::uint8_t>& payload) {
  const double t0 = now_seconds();
  std::vector<std::uint8_t> rec(1 + 8 + payload.size() + 8);
  rec[0] = kind;
  const std::uint64_t size = payload.size(), sum = fnv1a(payload.data(), payload.size());
  std::memcpy(rec.data() + 1, &size, 8);
  std::memcpy(rec.data() + 9, payload.data(), payload.size());
  std::memcpy(rec.data() + 9 + payload.size(), &sum, 8);
  std::size_t done = 0;
  while (done < rec.size()) {
    const ssize_t n = ::write(fd_, rec.data() + done, rec.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw Error(fmt::format("{}: cannot write the journal: {}", path_.string(),
                              std::strerror(n < 0 ? errno : ENOSPC)));
    done += std::size_t(n);
  }
  dirty_ = true;
  seconds_ += now_seconds() - t0;
}

void Journal::append(const Message& result) {
  write_record(kResult, encode(result));
  ++appended_;
}

void Journal::frame_written(int frame) {
  std::vector<std::uint8_t> p(4);
  const std::int32_t f = frame;
  std::memcpy(p.data(), &f, 4);
  write_record(kFrame, p);
  sync();
}

void Journal::tick(double now) {
  if (dirty_ && now - last_sync_ >= 1.0) {
    sync();
    last_sync_ = now;
  }
}

void Journal::sync() {
  if (!dirty_) return;
  const double t0 = now_seconds();
  const int rc = ::fsync(fd_);
  seconds_ += now_seconds() - t0;
  if (rc != 0)
    throw Error(fmt::format("{}: cannot flush the journal to disk: {}", path_.string(),
                            std::strerror(errno)));
  dirty_ = false;
}

void Journal::remove() {
  ::close(fd_);
  fd_ = -1;
  std::error_code ec;
  fs::remove(path_, ec);
}

}  // namespace dispatcher
