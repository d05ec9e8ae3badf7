#include "adapters/povray/povray_engine.h"

#include "adapters/povray/povray_options.h"
#include "adapters/process/process.h"
#include "adapters/process/sandbox.h"
#include "dispatcher/core/files.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <regex>
#include <set>

namespace dispatcher::povray {
namespace fs = std::filesystem;

namespace {

const fs::path kIncludeDir = "/usr/share/povray-3.7/include";
// What every host has of its own: programs, libraries, POV-Ray's include library.
const char* const kSystemDirs[] = {"/usr",  "/etc",  "/lib", "/lib32", "/lib64", "/bin",
                                   "/sbin", "/proc", "/sys", "/dev",   "/run"};

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// POV-Ray's own account of a failure: its error lines, else the tail of its console. POV-Ray
// wraps its console at 80 columns, continuing with a line that starts with one space.
std::string povray_says(const fs::path& log) {
  std::ifstream in(log);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    bool continues = line.size() > 1 && line[0] == ' ' && line[1] != ' ' && !lines.empty();
    if (continues)
      lines.back() += line;
    else
      lines.push_back(line);
  }
  static const std::regex error(R"((Parse Error|Fatal error|[Ee]rror:|^File '.*' line))");
  std::string out;
  for (auto& l : lines)
    if (std::regex_search(l, error)) out += (out.empty() ? "" : "\n  ") + l;
  return out.empty() ? tail_of_file(log, 6) : out;
}

class PovrayEngine : public Engine {
public:
  Capabilities capabilities(const EngineJob& job) const override {
    Settings s = settings_from(job.options);
    Capabilities caps;
    caps.sample_ranges = false;
    caps.block_grid = s.antialias && s.method == 1 ? s.block_size : 0;
    caps.channels = 3;
    return caps;
  }

  void prepare(const EngineJob& job, const Resources&) override {
    job_ = job;
    settings_ = settings_from(job.options);
    scene_ = fs::absolute(job.scene);
    if (!fs::is_regular_file(scene_)) throw Error(scene_.string() + ": no such scene file");
    exr_ = lower_extension(job.output) == ".exr";
    sandbox_ = std::make_unique<Sandbox>(scene_.parent_path(), kIncludeDir,
                                         job.options.get_bool("sandbox"));
    // No trial parse here: it would cost every rank a POV-Ray start-up before its first bucket.
    // A parse error makes povray exit with 1 on the first bucket, which stops the whole job
    // (FatalError) with POV-Ray's message instead of retrying.
  }

  // POV-Ray spends ~0.65 s of wall time starting before it renders: begin the buckets this
  // rank holds next while the current one renders, so that start-up is hidden.
  void upcoming(const std::vector<Bucket>& next) override {
    hinted_.clear();
    for (auto& b : next) {
      hinted_.push_back(b.id);
      if (!running_.count(b.id)) running_.emplace(b.id, start(b));
    }
  }

  Tile render(const Bucket& b) override {
    // A bucket revoked by the master may have been started on a hint: stop what is not needed.
    for (auto it = running_.begin(); it != running_.end();) {
      bool wanted = it->first == b.id ||
                    std::find(hinted_.begin(), hinted_.end(), it->first) != hinted_.end();
      it = wanted ? std::next(it) : running_.erase(it);
    }
    auto it = running_.find(b.id);
    Run run = it != running_.end() ? std::move(it->second) : start(b);
    if (it != running_.end()) running_.erase(it);
    return finish(run, b);
  }

  std::vector<std::string> features() const override {
    std::vector<std::string> f{"povray"};
    if (settings_.antialias) f.push_back("antialias_method_" + std::to_string(settings_.method));
    if (sandbox_ && sandbox_->enabled()) f.push_back("sandbox");
    return f;
  }

  int starts() const override { return starts_; }

  // POV-Ray itself says what it reads: one pixel of the first frame, rendered as a bucket is
  // (in the sandbox), under strace, and every file it opened for reading outside the system's
  // folders and its own private one.
  std::vector<fs::path> scene_files(const EngineJob& job) override {
    if (find_on_path("strace").empty())
      throw Error(
          "engine 'povray': staging a scene finds the files POV-Ray reads with strace "
          "(Debian: apt-get install strace)");
    prepare(job, {});
    Bucket one;
    one.frame = job.frames.front();
    one.rect = {0, 0, 1, 1};
    const fs::path trace = sandbox_->private_dir() / "files.strace";
    Run run = start(one, trace);
    finish(run, one);  // a scene that does not parse stops here with POV-Ray's message
    std::set<fs::path> files{scene_};
    std::ifstream in(trace);
    static const std::regex open(R"re(open(?:at)?\((?:AT_FDCWD, )?"([^"]+)", ([A-Z_|]+))re");
    std::smatch m;
    for (std::string line; std::getline(in, line);) {
      if (!std::regex_search(line, m, open) || m[2].str().find("O_RDONLY") == std::string::npos ||
          line.find("AT_FDCWD") == std::string::npos)
        continue;
      fs::path file = fs::path(m[1].str());
      if (file.is_relative()) file = sandbox_->private_dir() / file;  // POV-Ray's working dir
      file = file.lexically_normal();
      std::error_code ec;
      const bool system = std::any_of(std::begin(kSystemDirs), std::end(kSystemDirs),
                                      [&](const char* dir) { return is_within(file, dir); });
      if (!system && !is_within(file, sandbox_->private_dir()) && fs::is_regular_file(file, ec))
        files.insert(file);
    }
    return {files.begin(), files.end()};
  }

private:
  struct Run {
    Process process;
    fs::path dir;
    double started = 0;
  };

  std::vector<std::string> arguments(const Bucket& b, const fs::path& dir) const {
    const Rect& r = b.rect;
    const int W = job_.width, H = job_.height;
    // POV-Ray's region is 1-based and inclusive; an end of 1 means "the full width", so a
    // region ending at the first column or row renders one more and is cropped.
    int ec = std::max(r.x1, std::min(2, W)), er = std::max(r.y1, std::min(2, H));
    std::vector<std::string> a{"povray",
                               "-D",
                               "-V",
                               "+I" + scene_.string(),
                               "+O" + (dir / (exr_ ? "tile.exr" : "tile.png")).string(),
                               exr_ ? "+FE" : "+FN" + std::to_string(job_.bit_depth == 16 ? 16 : 8),
                               "+WT" + std::to_string(std::max(1, job_.threads)),
                               "+L" + scene_.parent_path().string(),
                               "+L" + kIncludeDir.string()};
    // Animation: the clock as POV-Ray's own .ini animation sets it, one frame at a time.
    if (job_.frames.size() > 1) {
      auto [lo, hi] = std::minmax_element(job_.frames.begin(), job_.frames.end());
      a.insert(a.end(), {"+KFI" + std::to_string(*lo), "+KFF" + std::to_string(*hi), "+KI0", "+KF1",
                         "+SF" + std::to_string(b.frame), "+EF" + std::to_string(b.frame)});
    }
    a.insert(a.end(), settings_.args.begin(), settings_.args.end());
    a.insert(a.end(), {"+W" + std::to_string(W), "+H" + std::to_string(H),
                       "+SC" + std::to_string(r.x0 + 1), "+EC" + std::to_string(ec),
                       "+SR" + std::to_string(r.y0 + 1), "+ER" + std::to_string(er)});
    return a;
  }

  // `trace`: run POV-Ray under strace, its file opens written there (scene_files).
  Run start(const Bucket& b, const fs::path& trace = {}) {
    const Rect& r = b.rect;
    if (r.x0 < 0 || r.y0 < 0 || r.x1 > job_.width || r.y1 > job_.height || r.x0 >= r.x1 ||
        r.y0 >= r.y1)  // a start after the end makes POV-Ray hang: never send one
      throw Error("invalid region for POV-Ray: " + std::to_string(r.x0) + "," +
                  std::to_string(r.y0) + "-" + std::to_string(r.x1) + "," + std::to_string(r.y1));
    Run run;
    run.dir =
        sandbox_->private_dir() / ("b" + std::to_string(b.id) + "_" + std::to_string(++serial_));
    fs::create_directories(run.dir);
    ProcessSpec spec = sandbox_->wrap(arguments(b, run.dir));
    if (!trace.empty())
      spec.argv.insert(spec.argv.begin(), {"strace", "-f", "-qq", "-e", "trace=open,openat", "-e",
                                           "status=successful", "-o", trace.string()});
    spec.stdout_file = run.dir / "console.txt";
    spec.stderr_file = run.dir / "console.txt";
    spec.memory_limit = job_.memory_limit;
    run.process = Process(spec);
    run.started = now();
    ++starts_;
    return run;
  }

  Tile finish(Run& run, const Bucket& b) {
    const fs::path log = run.dir / "console.txt";
    double left =
        job_.bucket_timeout > 0 ? std::max(0.01, job_.bucket_timeout - (now() - run.started)) : 0;
    auto status = run.process.wait(left);
    Tile tile;
    tile.bucket = b;
    tile.seconds = now() - run.started;
    auto cleanup = [&] {
      std::error_code ec;
      fs::remove_all(run.dir, ec);
    };
    if (!status) {
      cleanup();
      throw Error("povray took longer than bucket_timeout (" + std::to_string(job_.bucket_timeout) +
                  " s) and was killed");
    }
    if (run.process.out_of_memory()) {  // retried elsewhere, as a crash is
      cleanup();
      throw Error("povray: " + run.process.out_of_memory_message());
    }
    if (*status == 1) {  // parse or option error: no retry can help
      std::string says = povray_says(log);
      cleanup();
      throw FatalError("povray could not render " + scene_.string() + ":\n  " + says);
    }
    fs::path image;
    for (auto& e : fs::directory_iterator(run.dir))
      if (e.path().extension() == (exr_ ? ".exr" : ".png")) image = e.path();
    if (*status != 0 || image.empty()) {
      std::string says = tail_of_file(log, 6);
      cleanup();
      throw Error("povray " +
                  (*status != 0 ? "exited with status " + std::to_string(*status)
                                : std::string("wrote no image")) +
                  ":\n  " + says);
    }
    read_region(image, b.rect, tile);
    cleanup();
    return tile;
  }

  // The partial image is full size with black outside the region: crop the region.
  void read_region(const fs::path& image, const Rect& r, Tile& tile) const {
    auto in = OIIO::ImageInput::open(image.string());
    if (!in) throw Error("cannot read POV-Ray's image " + image.string() + ": " + OIIO::geterror());
    const auto& spec = in->spec();
    if (spec.width != job_.width || spec.height != job_.height || spec.nchannels < 3)
      throw Error("POV-Ray's image has an unexpected size or channel count");
    std::vector<float> all(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data()))
      throw Error("cannot read POV-Ray's image: " + in->geterror());
    tile.channels = 3;
    tile.encoding = exr_ ? Encoding::Linear : Encoding::Display;
    tile.pixels.resize(size_t(r.area()) * 3);
    size_t i = 0;
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x)
        for (int c = 0; c < 3; ++c)
          tile.pixels[i++] = all[(size_t(y) * spec.width + x) * spec.nchannels + c];
  }

  EngineJob job_;
  Settings settings_;
  fs::path scene_;
  bool exr_ = false;
  std::unique_ptr<Sandbox> sandbox_;
  std::map<int, Run> running_;  // started on a hint, not yet collected
  std::vector<int> hinted_;     // the buckets this rank holds next
  int serial_ = 0;
  int starts_ = 0;
};

}  // namespace

std::unique_ptr<Engine> make_engine() { return std::make_unique<PovrayEngine>(); }

void check_installed() {
  if (find_on_path("povray").empty())
    throw Error(
        "engine 'povray': the povray program is not on PATH (Debian: apt-get install povray)");
}

}  // namespace dispatcher::povray
