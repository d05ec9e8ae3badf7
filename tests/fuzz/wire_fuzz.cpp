// Every decoder of what ranks send each other: the wire's orders and messages (a corrupt
// message from a rank must not crash the master) and staging's list of files. Whatever
// decodes must encode again to bytes that decode to the same thing.
#include "dispatcher/core/errors.h"
#include "dispatcher/run/staging.h"
#include "dispatcher/run/wire.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace dispatcher;

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "%s: decoding what it encoded gave other bytes\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto bytes = encode(decode_order(data, size));
    if (encode(decode_order(bytes.data(), bytes.size())) != bytes) broken("order");
  } catch (const Error&) {  // a malformed order, said so
  }
  try {
    const auto bytes = encode(decode_message(data, size, 1));
    if (encode(decode_message(bytes.data(), bytes.size(), 1)) != bytes) broken("message");
  } catch (const Error&) {
  }
  try {
    const std::string text = Manifest::decode({reinterpret_cast<const char*>(data), size}).encode();
    if (Manifest::decode(text).encode() != text) broken("staging manifest");
  } catch (const Error&) {
  }
  return 0;
}
