#pragma once
// Shared helpers of the libFuzzer targets (test/fuzz/README.md).
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

namespace tandem::fuzz {

/// A property of the code under test failed: print it and abort (libFuzzer saves the input).
[[noreturn]] inline void violated(const char* what, const char* file, int line) {
  std::fprintf(stderr, "tandem fuzz: property violated at %s:%d: %s\n", file, line, what);
  std::abort();
}
#define TANDEM_FUZZ_CHECK(cond) \
  do { if (!(cond)) ::tandem::fuzz::violated(#cond, __FILE__, __LINE__); } while (0)

/// The fuzz input as an in-memory file, so that the loaders under test read it through their
/// own path-based entry points (the daemon's and the CLI's code path), without touching disk.
class MemFile {
 public:
  MemFile(const std::uint8_t* data, std::size_t size) {
    fd_ = memfd_create("tandem-fuzz", 0);
    if (fd_ < 0) { std::perror("memfd_create"); std::abort(); }
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(fd_, data + done, size - done);
      if (n <= 0) { std::perror("write"); std::abort(); }
      done += static_cast<std::size_t>(n);
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { ::close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

/// Reads doubles from the input: mode 0 takes 8 raw bytes each (every bit pattern, NaN
/// payloads, subnormals); mode 1 takes one byte each and maps it to a small value in
/// [−4, 4) or to one of the special values (NaN, ±Inf, ±1e300, ±0, the smallest subnormal).
class Doubles {
 public:
  Doubles(const std::uint8_t* data, std::size_t size, bool raw) : p_(data), n_(size), raw_(raw) {}
  bool empty() const { return n_ < (raw_ ? 8u : 1u); }
  double next() {
    if (raw_) {
      if (n_ < 8) return 0.0;
      double v;
      std::memcpy(&v, p_, 8);
      p_ += 8;
      n_ -= 8;
      return v;
    }
    if (n_ == 0) return 0.0;
    const std::uint8_t b = *p_++;
    --n_;
    switch (b) {
      case 255: return std::numeric_limits<double>::quiet_NaN();
      case 254: return std::numeric_limits<double>::infinity();
      case 253: return -std::numeric_limits<double>::infinity();
      case 252: return 1e300;
      case 251: return -1e300;
      case 250: return -0.0;
      case 249: return std::numeric_limits<double>::denorm_min();
      case 248: return 1e150;
      default: return (static_cast<double>(b) - 124.0) / 31.0;
    }
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  bool raw_;
};

}  // namespace tandem::fuzz
