#pragma once
// The wall clock as the messages' utime has it: µs since the Unix epoch (tandemd's I/O thread,
// tandem replay).
#include <chrono>
#include <cstdint>

namespace tandem::transport::detail {

inline std::int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace tandem::transport::detail
