#include "tandem/io/demonstration.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "tandem/core/error.hpp"

namespace tandem::io {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

[[noreturn]] void fail(const std::string& path, long line, const std::string& why) {
  throw Error(path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + why);
}

// Three-point derivative weights at x1 for nodes x0 < x1 < x2 (Lagrange).
void deriv3(double x0, double x1, double x2, double at, double w[3]) {
  w[0] = (2 * at - x1 - x2) / ((x0 - x1) * (x0 - x2));
  w[1] = (2 * at - x0 - x2) / ((x1 - x0) * (x1 - x2));
  w[2] = (2 * at - x0 - x1) / ((x2 - x0) * (x2 - x1));
}

}  // namespace

std::string CsvSchema::validate() const {
  if (position_columns.empty()) return "no position columns given";
  if (!velocity_columns.empty() && velocity_columns.size() != position_columns.size())
    return "velocity columns must be none or one per position column";
  if (time_column.empty() && !(sampling_period > 0.0 && std::isfinite(sampling_period)))
    return "give a time column or a positive sampling period";
  if (!(std::isfinite(velocity_scale) && velocity_scale != 0.0))
    return "velocity scale must be finite and non-zero";
  if (min_samples < 3) return "min_samples must be at least 3";
  return "";
}

Eigen::MatrixXd estimate_velocity(const Eigen::VectorXd& t, const Eigen::MatrixXd& p) {
  const Eigen::Index T = t.size();
  require(T >= 3 && p.rows() == T, "estimate_velocity: need at least 3 samples");
  Eigen::MatrixXd v(T, p.cols());
  double w[3];
  for (Eigen::Index k = 0; k < T; ++k) {
    const Eigen::Index c = std::min<Eigen::Index>(std::max<Eigen::Index>(k, 1), T - 2);
    deriv3(t(c - 1), t(c), t(c + 1), t(k), w);
    v.row(k) = w[0] * p.row(c - 1) + w[1] * p.row(c) + w[2] * p.row(c + 1);
  }
  return v;
}

Demonstration load_demonstration_csv(const std::string& path, const CsvSchema& schema) {
  const std::string bad = schema.validate();
  if (!bad.empty()) fail(path, 0, "invalid schema: " + bad);
  std::ifstream in(path);
  if (!in) fail(path, 0, "cannot open file");

  std::string line;
  long lineno = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++lineno;
    if (!trim(line).empty()) {
      header = split(line);
      break;
    }
  }
  if (header.empty()) fail(path, 0, "empty file (no header line)");

  auto column = [&](const std::string& name) -> size_t {
    for (size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    std::string have;
    for (const auto& h : header) have += (have.empty() ? "" : ",") + h;
    fail(path, 1, "missing column '" + name + "' (header has: " + have + ")");
  };
  std::vector<size_t> pos_idx, vel_idx;
  for (const auto& c : schema.position_columns) pos_idx.push_back(column(c));
  for (const auto& c : schema.velocity_columns) vel_idx.push_back(column(c));
  const bool has_time = !schema.time_column.empty();
  const size_t time_idx = has_time ? column(schema.time_column) : 0;

  std::vector<double> times, pos, vel;
  const size_t nd = pos_idx.size();
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    const auto cells = split(line);
    if (cells.size() != header.size())
      fail(path, lineno, std::to_string(cells.size()) + " fields, header has " +
                             std::to_string(header.size()));
    auto number = [&](size_t idx) {
      const std::string& s = cells[idx];
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v))
        fail(path, lineno, "column '" + header[idx] + "': not a finite number '" + s + "'");
      return v;
    };
    const double t = has_time ? number(time_idx)
                              : schema.sampling_period * static_cast<double>(times.size());
    if (!times.empty() && !(t > times.back()))
      fail(path, lineno, "time " + cells[time_idx] + " is not greater than the previous sample's");
    times.push_back(t);
    for (size_t i = 0; i < nd; ++i) pos.push_back(number(pos_idx[i]));
    for (size_t i = 0; i < vel_idx.size(); ++i)
      vel.push_back(schema.velocity_scale * number(vel_idx[i]));
  }
  const auto T = static_cast<Eigen::Index>(times.size());
  if (T < schema.min_samples)
    fail(path, 0, std::to_string(T) + " samples, at least " + std::to_string(schema.min_samples) +
                      " needed");

  Demonstration d;
  d.source = path;
  d.dofs = schema.position_columns;
  d.time = Eigen::Map<Eigen::VectorXd>(times.data(), T).array() - times.front();
  // Finite, increasing times can still overflow (−1e308 … 1e308) or collapse (1 and 1 + 2⁻⁵²
  // after −1e17) once shifted to start at 0 (found by test/fuzz/demonstration_csv).
  for (Eigen::Index k = 1; k < T; ++k)
    if (!(std::isfinite(d.time(k)) && d.time(k) > d.time(k - 1)))
      fail(path, 0, "times are not finite and strictly increasing once shifted to start at 0 (sample " +
                        std::to_string(k + 1) + ": span too wide or steps too small for double precision)");
  d.position = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      pos.data(), T, static_cast<Eigen::Index>(nd));
  if (!vel_idx.empty()) {
    d.velocity = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        vel.data(), T, static_cast<Eigen::Index>(nd));
    d.velocity_from_data = true;
  } else {
    d.velocity = estimate_velocity(d.time, d.position);
  }
  // Finite inputs can give infinite velocities: a velocity column times velocity_scale, or a
  // difference quotient of huge positions (test/fuzz/demonstration_csv).
  if (!d.velocity.allFinite())
    fail(path, 0, d.velocity_from_data ? "a velocity times velocity_scale overflows"
                                       : "the estimated velocity is not finite (positions too large for their time steps)");
  return d;
}

std::vector<Demonstration> load_demonstrations(const std::vector<std::string>& paths,
                                               const CsvSchema& schema) {
  require(!paths.empty(), "no demonstration files given");
  std::vector<Demonstration> out;
  out.reserve(paths.size());
  for (const auto& p : paths) out.push_back(load_demonstration_csv(p, schema));
  return out;
}

}  // namespace tandem::io
