#include "adapters/povray/povray_engine.h"

#include "adapters/povray/povray_options.h"
#include "adapters/povray/scene_scan.h"
#include "adapters/process/process.h"
#include "adapters/process/sandbox.h"
#include "dispatcher/core/files.h"
#include "dispatcher/core/image_read.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <mutex>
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

// The radiosity cache of the whole frame (POV-Ray's Radiosity_File_Name), a shared resource.
const char* const kRadiosityCache = "povray.radiosity";

// Whether the job's buckets can load one whole-frame radiosity cache, and if not, why not.
struct RadiosityPlan {
  bool used = false;    // the scene has a radiosity block
  bool share = false;   // one pretrace for the frame, loaded by every bucket
  std::string why_not;  // used && !share: the reason
};

RadiosityPlan plan_radiosity(const EngineJob& job, const SceneScan& scan) {
  RadiosityPlan plan;
  plan.used = scan.has("radiosity");
  if (!plan.used) return plan;
  if (!job.options.get_bool("share_radiosity"))
    plan.why_not = "povray.share_radiosity is off";
  else if (scan.has("load_file") || scan.has("save_file"))
    plan.why_not =
        "the scene names its own radiosity file (load_file/save_file), which every bucket reads "
        "or writes as the scene says";
  else if (job.frames.size() > 1)
    plan.why_not =
        "an animation's frames each need their own pretrace, which is not shared (--bucket frames "
        "renders each frame whole, without seams)";
  plan.share = plan.why_not.empty();
  return plan;
}

class PovrayEngine : public Engine {
  static constexpr int kBucketsPerWorker = 3, kPrefetch = 2;

public:
  Capabilities capabilities(const EngineJob& job) const override {
    Settings s = settings_from(job.options);
    Capabilities caps;
    caps.sample_ranges = false;
    caps.block_grid = s.antialias && s.method == 1 ? s.block_size : 0;
    caps.channels = 3;
    caps.starts_queued = true;  // upcoming(): a povray per held bucket
    return caps;
  }

  // Every bucket costs a povray process: ~0.65 s of wall time to start (hidden: a rank starts
  // the buckets it holds at once), a parse of the scene and ~0.1 s of CPU. About 3 tiles per
  // worker keeps that small and still balances (12 tiles on 2 workers took 6-12 % longer than
  // 6, measured with scripts/bench-defaults: README, "Default buckets").
  DispatchDefaults dispatch_defaults(const EngineJob& job, int workers) const override {
    DispatchDefaults d;
    const int buckets = kBucketsPerWorker * std::max(1, workers);
    d.bucket_size = tile_edge_for(job.width, job.height, buckets, 32, 64);
    d.prefetch = kPrefetch;
    d.rule = fmt::format(
        "about {} tiles per worker ({} a frame), on POV-Ray's 32 px grid, at least 64 px",
        kBucketsPerWorker, buckets);
    return d;
  }

  std::vector<std::string> resource_names(const EngineJob& job) const override {
    if (!plan_radiosity(job, scan_scene(job.scene, kIncludeDir)).share) return {};
    return {kRadiosityCache};
  }

  std::vector<std::uint8_t> build_resource(const std::string& name, const EngineJob& job) override {
    if (name != kRadiosityCache)
      throw Error(fmt::format("engine 'povray': no resource '{}'", name));
    PovrayEngine builder;
    builder.setup(job);
    return builder.pretrace();
  }

  void prepare(const EngineJob& job, const Resources& resources) override {
    setup(job);
    scan_ = scan_scene(scene_, kIncludeDir);
    radiosity_ = plan_radiosity(job, scan_);
    if (!radiosity_.share) return;
    const std::vector<std::uint8_t>* cache = resources.find(kRadiosityCache);
    std::vector<std::uint8_t> own;
    cache_built_here_ = cache == nullptr;
    if (cache_built_here_) {  // one process: its own pretrace, the same as rank 0's
      own = pretrace();
      cache = &own;
    }
    cache_bytes_ = cache->size();
    if (cache->empty()) return;  // POV-Ray wrote none: the scene switched radiosity off
    cache_ = sandbox_->private_dir() / "radiosity.rca";
    std::ofstream out(cache_, std::ios::binary);
    out.write(reinterpret_cast<const char*>(cache->data()), std::streamsize(cache->size()));
    if (!out) throw Error(fmt::format("cannot write the radiosity cache {}", cache_.string()));
  }

  // Everything but the scene's features and the radiosity cache.
  void setup(const EngineJob& job) {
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
    std::lock_guard lock(runs_mutex_);
    hinted_.clear();
    for (auto& b : next) {
      hinted_.push_back(b.id);
      if (!running_.count(b.id)) running_.emplace(b.id, start(b));
    }
  }

  // Another thread: stops the POV-Ray rendering the current bucket (start-up included, which
  // is most of what a cancelled copy would still cost), so finish() throws Cancelled.
  void cancel() override {
    std::lock_guard lock(cancel_mutex_);
    cancel_ = true;
    if (current_) current_->interrupt();
  }

  Tile render(const Bucket& b) override {
    {
      std::lock_guard lock(cancel_mutex_);
      cancel_ = false;
    }
    Run run;
    {
      std::lock_guard lock(runs_mutex_);
      // A bucket revoked by the master may have been started on a hint: stop what is not needed.
      for (auto it = running_.begin(); it != running_.end();) {
        bool wanted = it->first == b.id ||
                      std::find(hinted_.begin(), hinted_.end(), it->first) != hinted_.end();
        it = wanted ? std::next(it) : running_.erase(it);
      }
      auto it = running_.find(b.id);
      run = it != running_.end() ? std::move(it->second) : start(b);
      if (it != running_.end()) running_.erase(it);
    }
    return finish(run, b);
  }

  std::vector<std::string> features() const override {
    std::vector<std::string> f{"povray"};
    if (settings_.antialias) f.push_back("antialias_method_" + std::to_string(settings_.method));
    if (radiosity_.used) f.push_back(cache_.empty() ? "radiosity_per_bucket" : "radiosity_shared");
    if (sandbox_ && sandbox_->enabled()) f.push_back("sandbox");
    return f;
  }

  int starts() const override { return starts_; }

  std::vector<std::string> notes() const override {
    std::vector<std::string> n;
    if (radiosity_.used && !cache_.empty())
      n.push_back(fmt::format(
          "povray: radiosity: one pretrace of the whole frame (anti-aliasing off, one thread), "
          "its cache of {} bytes {}, loaded by every bucket (+RFI): no seams between separate "
          "pretraces; each bucket still adds samples of its own where the cache has none, so the "
          "frame is close to one povray render, not bit-identical",
          cache_bytes_, cache_built_here_ ? "built by this process" : "built on rank 0 and sent"));
    else if (radiosity_.used && radiosity_.share)
      n.push_back(
          "povray: radiosity: the whole-frame pretrace wrote no cache (the scene's radiosity is "
          "off): every bucket runs as it is");
    else if (radiosity_.used)
      n.push_back(fmt::format(
          "povray: radiosity: not shared, {}: each bucket runs its own radiosity pretrace over "
          "its region, so the frame differs from one povray render (seams between buckets)",
          radiosity_.why_not));
    for (auto& note : split_notes(scan_, std::max(1, job_.threads))) n.push_back(note);
    return n;
  }

  // POV-Ray itself says what it reads: one pixel of the first frame, rendered as a bucket is
  // (in the sandbox), under strace, and every file it opened for reading outside the system's
  // folders and its own private one.
  std::vector<fs::path> scene_files(const EngineJob& job) override {
    if (find_on_path("strace").empty())
      throw Error(
          "engine 'povray': staging a scene finds the files POV-Ray reads with strace "
          "(Debian: apt-get install strace)");
    setup(job);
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
    if (!cache_.empty()) a.insert(a.end(), {"+RFI", "-RFO", "+RF" + cache_.string()});
    a.insert(a.end(), {"+W" + std::to_string(W), "+H" + std::to_string(H),
                       "+SC" + std::to_string(r.x0 + 1), "+EC" + std::to_string(ec),
                       "+SR" + std::to_string(r.y0 + 1), "+ER" + std::to_string(er)});
    return a;
  }

  // The radiosity cache of the whole frame, as POV-Ray writes it (Radiosity_To_File) after a
  // render of the frame without anti-aliasing (the pretrace and one sample per pixel) on one
  // thread (POV-Ray's radiosity differs between +WT1 and +WT2 runs): empty when the scene has
  // no radiosity after all. Throws Error (FatalError: the scene does not parse).
  std::vector<std::uint8_t> pretrace() {
    Bucket frame;
    frame.id = -1;
    frame.frame = job_.frames.front();
    frame.rect = {0, 0, job_.width, job_.height};
    std::vector<std::uint8_t> bytes;
    const fs::path file = sandbox_->private_dir() / "pretrace.rca";
    Run run = start(frame, {}, {"-A", "+WT1", "-RFI", "+RFO", "+RF" + file.string()});
    finish(run, frame, [&] {
      std::ifstream in(file, std::ios::binary);
      bytes = {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    });
    std::error_code ec;
    fs::remove(file, ec);
    return bytes;
  }

  // `trace`: run POV-Ray under strace, its file opens written there (scene_files). `extra`:
  // options after the bucket's own.
  Run start(const Bucket& b, const fs::path& trace = {},
            const std::vector<std::string>& extra = {}) {
    const Rect& r = b.rect;
    if (r.x0 < 0 || r.y0 < 0 || r.x1 > job_.width || r.y1 > job_.height || r.x0 >= r.x1 ||
        r.y0 >= r.y1)  // a start after the end makes POV-Ray hang: never send one
      throw Error(fmt::format("invalid region for POV-Ray: {},{}-{},{}", r.x0, r.y0, r.x1, r.y1));
    Run run;
    run.dir =
        sandbox_->private_dir() / ("b" + std::to_string(b.id) + "_" + std::to_string(++serial_));
    fs::create_directories(run.dir);
    std::vector<std::string> argv = arguments(b, run.dir);
    argv.insert(argv.end(), extra.begin(), extra.end());
    ProcessSpec spec = sandbox_->wrap(argv);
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

  // `keep`: called with the run's directory still there, before it is removed.
  Tile finish(Run& run, const Bucket& b, const std::function<void()>& keep = {}) {
    const fs::path log = run.dir / "console.txt";
    double left =
        job_.bucket_timeout > 0 ? std::max(0.01, job_.bucket_timeout - (now() - run.started)) : 0;
    {
      std::lock_guard lock(cancel_mutex_);
      current_ = &run.process;
      if (cancel_) run.process.interrupt();
    }
    auto status = run.process.wait(left);
    bool cancelled = false;
    {
      std::lock_guard lock(cancel_mutex_);
      current_ = nullptr;
      cancelled = cancel_;
    }
    Tile tile;
    tile.bucket = b;
    tile.seconds = now() - run.started;
    auto cleanup = [&] {
      std::error_code ec;
      fs::remove_all(run.dir, ec);
    };
    if (cancelled) {
      cleanup();
      throw Cancelled("povray: bucket cancelled");
    }
    if (!status) {
      cleanup();
      throw Error(fmt::format("povray took longer than bucket_timeout ({:g} s) and was killed",
                              job_.bucket_timeout));
    }
    if (run.process.out_of_memory()) {  // retried elsewhere, as a crash is
      cleanup();
      throw Error("povray: " + run.process.out_of_memory_message());
    }
    if (*status == 1) {  // parse or option error: no retry can help
      std::string says = povray_says(log);
      cleanup();
      // ... except POV-Ray's own start-up on a loaded host (measured under a load of 12 on 2
      // cores: "Timed out waiting for worker thread startup", exit 1): another try.
      if (says.find("Timed out waiting for worker thread startup") != std::string::npos)
        throw Error("povray could not start its threads in time:\n  " + says);
      throw FatalError("povray could not render " + scene_.string() + ":\n  " + says);
    }
    fs::path image;
    for (auto& e : fs::directory_iterator(run.dir))
      if (e.path().extension() == (exr_ ? ".exr" : ".png")) image = e.path();
    if (*status != 0 || image.empty()) {
      std::string says = tail_of_file(log, 6);
      cleanup();
      throw Error(fmt::format("povray {}:\n  {}",
                              *status != 0 ? fmt::format("exited with status {}", *status)
                                           : std::string("wrote no image"),
                              says));
    }
    read_region(image, b.rect, tile);
    if (keep) keep();
    cleanup();
    return tile;
  }

  // The partial image is full size with black outside the region: crop the region.
  void read_region(const fs::path& image, const Rect& r, Tile& tile) const {
    const DecodedImage all = read_image(image);
    if (all.width != job_.width || all.height != job_.height || all.channels < 3)
      throw Error("POV-Ray's image has an unexpected size or channel count");
    tile.channels = 3;
    tile.encoding = exr_ ? Encoding::Linear : Encoding::Display;
    tile.pixels.resize(size_t(r.area()) * 3);
    size_t i = 0;
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x)
        for (int c = 0; c < 3; ++c)
          tile.pixels[i++] = all.pixels[(size_t(y) * all.width + x) * all.channels + c];
  }

  EngineJob job_;
  Settings settings_;
  fs::path scene_;
  bool exr_ = false;
  std::unique_ptr<Sandbox> sandbox_;
  SceneScan scan_;
  RadiosityPlan radiosity_;
  fs::path cache_;  // the whole frame's radiosity cache, loaded by every bucket; empty: none
  std::size_t cache_bytes_ = 0;
  bool cache_built_here_ = false;
  std::mutex runs_mutex_;       // upcoming() may come from the worker loop's thread
  std::map<int, Run> running_;  // started on a hint, not yet collected
  std::mutex cancel_mutex_;     // cancel() comes from the worker loop's thread
  bool cancel_ = false;
  Process* current_ = nullptr;  // the run finish() waits for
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
