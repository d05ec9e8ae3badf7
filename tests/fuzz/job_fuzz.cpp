// The job file (TOML) and the command line's settings: the input is a job file, optionally
// followed by a line "#@command-line" and settings as `--set` takes them, one KEY=VALUE a
// line. The job file sits in jobs/, so its relative paths reach the scenes there.
#include "dispatcher/core/errors.h"
#include "dispatcher/run/job.h"

#include <cstdint>
#include <string>
#include <vector>

using namespace dispatcher;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::string marker = "\n#@command-line\n";
  const std::size_t split = input.find(marker);
  const std::string toml = input.substr(0, split);
  std::vector<Setting> settings;
  for (std::size_t at = split == std::string::npos ? input.size() : split + marker.size();
       at < input.size();) {
    std::size_t eol = input.find('\n', at);
    if (eol == std::string::npos) eol = input.size();
    const std::string line = input.substr(at, eol - at), key = line.substr(0, line.find('='));
    settings.push_back({key, line.substr(std::min(line.size(), key.size() + 1)),
                        "command line (--set " + line + ")"});
    at = eol + 1;
  }
  try {
    const Job job = load_job_text(DISPATCHER_SOURCE_DIR "/jobs/fuzz.toml", &toml, settings);
    // What a run asks of a job next: its paths, bucket size and where each key came from.
    (void)job.output_for_frame(job.frames.back());
    (void)job.journal_path();
    (void)job.effective_bucket_size();
    for (const KeyDoc& k : job_keys()) (void)job.origin_of(k.key);
  } catch (const Error&) {  // a clear error naming the file, line and key
  }
  return 0;
}
