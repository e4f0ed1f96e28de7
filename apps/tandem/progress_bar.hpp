#pragma once
// A one-line progress bar on stderr, drawn only when stderr is a terminal.
#include <unistd.h>

#include <cstdio>
#include <string>

namespace tandem::cli {

class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : on_(enabled && isatty(STDERR_FILENO)) {}
  ~ProgressBar() { finish(); }
  void update(double fraction, const std::string& what) {
    if (!on_) return;
    const int width = 30, filled = static_cast<int>(fraction * width + 0.5);
    std::string bar(static_cast<size_t>(filled), '#');
    bar.resize(width, '.');
    std::string label = what.size() > 45 ? what.substr(0, 45) : what;
    std::fprintf(stderr, "\r[%s] %3d%% %-45s", bar.c_str(), static_cast<int>(fraction * 100 + 0.5), label.c_str());
    std::fflush(stderr);
    drawn_ = true;
  }
  void finish() {
    if (on_ && drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  bool on_;
  bool drawn_ = false;
};

}  // namespace tandem::cli
