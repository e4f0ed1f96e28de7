#pragma once
/// @file
/// Decoding a raw LCM payload into a caller-owned (preallocated) message, with the reason of a
/// failure and no exception escaping.
///
/// lcm-gen's `Msg::decode(buf, offset, maxlen)` returns < 0 both for a wrong fingerprint and
/// for a truncated payload. decode_into() tells them apart by reading the 8-byte big-endian
/// fingerprint first, and it also refuses a payload longer than the message it decodes to
/// (trailing bytes: a sender with another definition of the same size prefix).
///
/// For message types with fixed-size fields only (human_pose_t, robot_joint_state_t,
/// joint_target_t) decoding touches no heap (test/validate/test_no_alloc_validate.cpp). Types
/// with strings or variable-length arrays (task_belief_t, daemon_status_t) allocate, and
/// lcm-gen does not bound their element counts: a forged count is caught (negative counts and
/// impossible sizes end as std::length_error or std::bad_alloc, turned into `undecodable`),
/// but only after the allocation attempt. Decode those off the real-time thread. For
/// task_belief_t, decode_into() first checks that the payload can hold num_tasks entries at
/// their smallest size (CountBound below): before that check a forged count of ~2·10⁸ made
/// lcm-gen allocate gigabytes before failing (found by test/fuzz, docs/reliability.md).

#include <cstddef>
#include <cstdint>
#include <limits>
#include <tandem/task_belief_t.hpp>

namespace tandem::transport {

enum class DecodeStatus {
  ok = 0,
  undecodable,        ///< too short, trailing bytes, or lcm-gen's decode failed
  wrong_fingerprint,  ///< the payload's first 8 bytes are another type's fingerprint
};

/// Short name of a DecodeStatus ("ok", "undecodable", "wrong_fingerprint").
inline const char* to_string(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::ok: return "ok";
    case DecodeStatus::undecodable: return "undecodable";
    case DecodeStatus::wrong_fingerprint: return "wrong_fingerprint";
  }
  return "unknown";
}

/// The fingerprint at the start of an LCM payload (big-endian int64). Needs size ≥ 8.
inline std::int64_t payload_fingerprint(const void* data) noexcept {
  const auto* b = static_cast<const std::uint8_t*>(data);
  std::uint64_t h = 0;
  for (int i = 0; i < 8; ++i) h = (h << 8) | b[i];
  return static_cast<std::int64_t>(h);
}

/// Whether the element counts declared in a payload fit in its size (checked before lcm-gen
/// allocates). Types with fixed-size fields only: always true.
template <class Msg>
struct CountBound {
  static bool fits(const std::uint8_t*, std::size_t) noexcept { return true; }
};
/// task_belief_t: hash 8, utime 8, seq 8 bytes, num_tasks (int32, bytes 24..27), then per task
/// a string (int32 length + at least the NUL) and two doubles, ≥ 21 bytes; then decision 4,
/// decision_name ≥ 5 and observed_fraction 8 bytes.
template <>
struct CountBound<tandem::task_belief_t> {
  static bool fits(const std::uint8_t* b, std::size_t size) noexcept {
    if (size < 28) return false;
    const auto n = static_cast<std::int32_t>((std::uint32_t{b[24]} << 24) | (std::uint32_t{b[25]} << 16) |
                                             (std::uint32_t{b[26]} << 8) | std::uint32_t{b[27]});
    if (n < 0) return false;
    return 28u + 21u * static_cast<std::uint64_t>(n) + 17u <= size;
  }
};

/// Decodes `size` bytes at `data` into `out` (an lcm-gen C++ type). On anything but ok, the
/// content of `out` is unspecified (decode into scratch and copy if the old value matters).
template <class Msg>
DecodeStatus decode_into(const void* data, std::size_t size, Msg& out) noexcept {
  if (data == nullptr || size < 8 || size > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return DecodeStatus::undecodable;
  if (payload_fingerprint(data) != Msg::getHash()) return DecodeStatus::wrong_fingerprint;
  if (!CountBound<Msg>::fits(static_cast<const std::uint8_t*>(data), size)) return DecodeStatus::undecodable;
  try {
    const int n = out.decode(data, 0, static_cast<int>(size));
    if (n < 0 || static_cast<std::size_t>(n) != size) return DecodeStatus::undecodable;
  } catch (...) {
    return DecodeStatus::undecodable;
  }
  return DecodeStatus::ok;
}

}  // namespace tandem::transport
