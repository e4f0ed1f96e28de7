#pragma once
// Helpers shared by tandem's tests: temporary files, seeded random data, data-folder lookup.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

namespace tandem::test {

/// True in the sanitizer build (compile definition TANDEM_SMALL_TESTS, on with TANDEM_SANITIZE):
/// the heavy tests (Monte Carlo references, evaluations on recorded data) run the same code paths
/// on a smaller workload there (fewer Monte Carlo samples, tolerances following the standard
/// error; fewer folds or letters), so that every C++ test runs under ASan + UBSan within the test
/// command's budget. Their full-size checks run in the Release build.
#ifdef TANDEM_SMALL_TESTS
inline constexpr bool kSmallWorkload = true;
#else
inline constexpr bool kSmallWorkload = false;
#endif

/// Samples per batch of the Monte Carlo references (100 batches): 10⁴, or 10³ in the small
/// workload.
inline constexpr int kMcPerBatch = kSmallWorkload ? 1000 : 10000;
/// How much larger a standard error is with kMcPerBatch than with 10⁴ samples per batch
/// (√10 in the small workload, 1 otherwise): bounds stated against the 10⁶-sample standard error
/// scale by it.
inline const double kMcSeScale = std::sqrt(10000.0 / kMcPerBatch);

/// A file with the given content in a fresh temporary folder; removed with the object.
class TempFile {
 public:
  TempFile(const std::string& name, const std::string& content) {
    dir_ = std::filesystem::temp_directory_path() /
           ("tandem_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / name).string();
    std::ofstream(path_) << content;
  }
  ~TempFile() { std::filesystem::remove_all(dir_); }
  const std::string& path() const { return path_; }

 private:
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::filesystem::path dir_;
  std::string path_;
};

/// The whole content of a file ("" when it cannot be read).
inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Same shape and the same bits in every entry (NaNs with the same payload compare equal).
inline bool same_bits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

/// Standard-normal matrix from a seeded generator (never Eigen::Random).
inline Eigen::MatrixXd randn(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = n(rng);
  return m;
}

/// The shipped data folder (data/ in the repository).
inline std::string data_dir() { return TANDEM_DATA_DIR; }

/// ../shared/data, or "" when absent (tests then skip with a message).
inline std::string shared_data_dir() {
  return std::filesystem::is_directory(TANDEM_SHARED_DATA_DIR) ? TANDEM_SHARED_DATA_DIR : "";
}

/// Linear resampling of the rows of P (a stream of n ≥ 2 samples) to m ≥ 2 samples over the
/// same motion: the same path at speed (n−1)/(m−1) times the original.
inline Eigen::MatrixXd resample_rows(const Eigen::MatrixXd& P, int m) {
  const int n = static_cast<int>(P.rows());
  Eigen::MatrixXd Q(m, P.cols());
  for (int k = 0; k < m; ++k) {
    const double u = static_cast<double>(k) * (n - 1) / (m - 1);
    const int i = std::min(static_cast<int>(std::floor(u)), n - 2);
    const double lam = u - i;
    Q.row(k) = (1.0 - lam) * P.row(i) + lam * P.row(i + 1);
  }
  return Q;
}

/// Exit code and output of one run of a program.
struct CliResult {
  int code;
  std::string output;  ///< stdout, and stderr when merged
};

/// Runs `PROGRAM ARGS` (a shell command line), stderr merged into stdout or discarded.
inline CliResult run_program(const std::string& program, const std::string& args, bool merge_stderr = true) {
  const std::string cmd = program + " " + args + (merge_stderr ? " 2>&1" : " 2>/dev/null");
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 512> buf{};
  while (p && fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int status = p ? pclose(p) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

#ifdef TANDEM_CLI
/// Runs `tandem ARGS` (a shell command line), stderr merged into stdout.
inline CliResult run_cli(const std::string& args) { return run_program(TANDEM_CLI, args); }
#endif

}  // namespace tandem::test
