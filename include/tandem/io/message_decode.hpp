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
/// task_belief_t and daemon_status_t, decode_into() first checks that the payload can hold
/// num_tasks entries at their smallest size and that every string length is in range
/// (PayloadBound below): before that check a forged count of ~2·10⁸ made lcm-gen allocate
/// gigabytes before failing, and a string length of INT32_MIN overflowed (found by test/fuzz,
/// docs/reliability.md).

#include <cstddef>
#include <cstdint>
#include <limits>
#include <tandem/daemon_status_t.hpp>
#include <tandem/task_belief_t.hpp>

namespace tandem::io {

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

/// Whether the element counts and string lengths declared in a payload fit in its size,
/// checked before lcm-gen's decode runs. lcm-gen trusts both: a forged count makes it allocate
/// before it fails, and a string length of INT32_MIN makes it compute `length − 1` with signed
/// overflow (undefined behaviour; in practice a 2 GB read past the buffer). Types with
/// fixed-size fields only: always true.
template <class Msg>
struct PayloadBound {
  static bool fits(const std::uint8_t*, std::size_t) noexcept { return true; }
};

namespace detail {
inline std::int32_t be_int32(const std::uint8_t* b) noexcept {
  return static_cast<std::int32_t>((std::uint32_t{b[0]} << 24) | (std::uint32_t{b[1]} << 16) |
                                   (std::uint32_t{b[2]} << 8) | std::uint32_t{b[3]});
}
/// An LCM string at `pos`: int32 length (with the NUL) in [1, bytes left after it]; advances pos.
inline bool skip_string(const std::uint8_t* b, std::size_t size, std::size_t& pos) noexcept {
  if (size < 4 || pos > size - 4) return false;
  const std::int32_t len = be_int32(b + pos);
  pos += 4;
  if (len < 1 || static_cast<std::size_t>(len) > size - pos) return false;
  pos += static_cast<std::size_t>(len);
  return true;
}
}  // namespace detail

/// task_belief_t: hash 8, utime 8, seq 8 bytes, num_tasks (int32, bytes 24..27), then per task
/// a string (int32 length + at least the NUL) and two doubles, ≥ 21 bytes; then decision 4,
/// decision_name ≥ 5 and observed_fraction 8 bytes. Every string length is checked too.
template <>
struct PayloadBound<tandem::task_belief_t> {
  static bool fits(const std::uint8_t* b, std::size_t size) noexcept {
    if (size < 28) return false;
    const std::int32_t n = detail::be_int32(b + 24);
    if (n < 0 || 28u + 21u * static_cast<std::uint64_t>(n) + 17u > size) return false;
    std::size_t pos = 28;
    for (std::int32_t i = 0; i < n; ++i)
      if (!detail::skip_string(b, size, pos)) return false;
    pos += 16u * static_cast<std::size_t>(n) + 4u;  // probability, normalised, decision
    return pos <= size && detail::skip_string(b, size, pos);
  }
};

/// daemon_status_t: hash 8, utime 8, seq 8, state 1 byte, then the strings state_name and
/// message (the rest is fixed-size and left to lcm-gen's own length checks).
template <>
struct PayloadBound<tandem::daemon_status_t> {
  static bool fits(const std::uint8_t* b, std::size_t size) noexcept {
    std::size_t pos = 25;
    return size >= pos && detail::skip_string(b, size, pos) && detail::skip_string(b, size, pos);
  }
};

/// Decodes `size` bytes at `data` into `out` (an lcm-gen C++ type). On anything but ok, the
/// content of `out` is unspecified (decode into scratch and copy if the old value matters).
template <class Msg>
DecodeStatus decode_into(const void* data, std::size_t size, Msg& out) noexcept {
  if (data == nullptr || size < 8 || size > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return DecodeStatus::undecodable;
  if (payload_fingerprint(data) != Msg::getHash()) return DecodeStatus::wrong_fingerprint;
  if (!PayloadBound<Msg>::fits(static_cast<const std::uint8_t*>(data), size)) return DecodeStatus::undecodable;
  try {
    const int n = out.decode(data, 0, static_cast<int>(size));
    if (n < 0 || static_cast<std::size_t>(n) != size) return DecodeStatus::undecodable;
  } catch (...) {
    return DecodeStatus::undecodable;
  }
  return DecodeStatus::ok;
}

}  // namespace tandem::io
