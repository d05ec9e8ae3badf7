#include "dispatcher/core/clock.h"
#include "dispatcher/core/errors.h"
#include "dispatcher/core/files.h"
#include "dispatcher/core/suggest.h"

#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>

namespace fs = std::filesystem;

namespace dispatcher {

double now_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

namespace {
double cpu_clock(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
}  // namespace

double process_cpu_seconds() { return cpu_clock(CLOCK_PROCESS_CPUTIME_ID); }
double thread_cpu_seconds() { return cpu_clock(CLOCK_THREAD_CPUTIME_ID); }

bool is_within(const std::filesystem::path& path, const std::filesystem::path& dir) {
  const auto rel = path.lexically_relative(dir);
  return !rel.empty() && *rel.begin() != "..";
}

std::string lower_extension(const fs::path& path) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

void write_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  if (!path.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    if (ec)
      throw Error(fmt::format("{}: cannot make the directory: {}", path.parent_path().string(),
                              ec.message()));
  }
  // The temporary keeps the extension: image writers choose the format by it.
  const fs::path tmp = path.parent_path() / fmt::format(".{}.partial-{}{}", path.stem().string(),
                                                        getpid(), path.extension().string());
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(fmt::format("{}: cannot move the finished file into place: {}", path.string(),
                            ec.message()));
  }
}

void write_text_atomically(const fs::path& path, const std::string& text) {
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) throw Error(fmt::format("{}: cannot write the file (disk full?)", path.string()));
  });
}

std::string display_path(const fs::path& path) {
  std::error_code ec;
  const fs::path full = fs::weakly_canonical(fs::absolute(path), ec);
  if (ec) return path.lexically_normal().string();
  const fs::path here = fs::weakly_canonical(fs::current_path(), ec);
  if (!ec) {
    const fs::path inside = full.lexically_relative(here);
    if (!inside.empty() && *inside.begin() != "..") return inside.string();
  }
  return full.string();
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string nearest_name(const std::string& word, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_distance = 3;
  for (const auto& k : known) {
    const std::size_t d = edit_distance(word, k);
    if (d < best_distance) best_distance = d, best = k;
  }
  return best;
}

std::string suggestion(const std::string& key, const std::vector<std::string>& known) {
  const std::string best = nearest_name(key, known);
  return best.empty() ? "" : fmt::format(" (did you mean '{}'?)", best);
}

}  // namespace dispatcher
