// The one wire format of every message between master and workers: a versioned header
// (magic, version, kind, payload size) and a payload of fixed-width little-endian fields.
// Decoding checks every size: a truncated, oversized or corrupt buffer is an Error, never a
// crash (a rank's message is untrusted input to the master).
#pragma once

#include "dispatcher/run/link.h"

#include <cstdint>
#include <vector>

namespace dispatcher {

constexpr std::uint16_t kWireVersion = 4;
constexpr std::size_t kWireMaxBytes = std::size_t(1) << 31;  // larger messages are refused

std::vector<std::uint8_t> encode(const Order& order);
std::vector<std::uint8_t> encode(const Message& message);

// Throw Error saying what was wrong with the buffer. `rank` fills Message::rank.
Order decode_order(const std::uint8_t* data, std::size_t size);
Message decode_message(const std::uint8_t* data, std::size_t size, int rank);

}  // namespace dispatcher
