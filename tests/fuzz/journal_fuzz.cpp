// The journal reader on corrupt and torn journals: a clear error or what the journal holds,
// never a crash; then what --resume does with it (the identity compared with this job's).
#include "dispatcher/core/errors.h"
#include "dispatcher/run/journal.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace dispatcher;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const nlohmann::json kIdentity = {
      {"engine", "builtin"},
      {"files", {{"scene.pov", "0123456789abcdef"}}},
      {"settings", {{"width", 320}, {"height", 240}, {"spp", 16}, {"frames", {1}}}}};
  try {
    const auto c = Journal::parse({reinterpret_cast<const char*>(data), size}, "out.png.journal");
    if (c.good_bytes > size || c.torn != (c.good_bytes < size)) {
      std::fprintf(stderr, "journal: %zu good bytes of %zu, torn %d\n", c.good_bytes, size,
                   int(c.torn));
      std::abort();
    }
    (void)identity_difference(c.identity, kIdentity);
  } catch (const Error&) {  // not a journal, or one without its header: said so
  }
  return 0;
}
