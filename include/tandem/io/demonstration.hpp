#pragma once
/// @file
/// One recorded demonstration of one agent (human or robot), and its CSV loader.
///
/// CSV schema (docs/demonstrations.md): one file per demonstration, a header line of column
/// names, comma-separated numbers below it. Named columns map to degrees of freedom; time comes
/// from a time column (seconds, strictly increasing) or from a fixed sampling period. Velocity
/// columns are optional; without them velocities are estimated (see estimate_velocity()).
/// Loading is all-or-nothing: any bad value rejects the file with file, line and reason.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tandem::io {

struct Demonstration {
  std::string source;              ///< where it was read from (file path)
  std::vector<std::string> dofs;   ///< degree-of-freedom names (the position columns)
  Eigen::VectorXd time;            ///< T sample times [s], time(0) = 0, strictly increasing
  Eigen::MatrixXd position;        ///< T × n_dof
  Eigen::MatrixXd velocity;        ///< T × n_dof [unit/s]
  bool velocity_from_data = false; ///< true: velocity columns were read; false: estimated

  int samples() const { return static_cast<int>(time.size()); }
  int n_dof() const { return static_cast<int>(position.cols()); }
  double duration() const { return time.size() ? time(time.size() - 1) : 0.0; }
};

/// How to read a demonstration CSV.
struct CsvSchema {
  std::vector<std::string> position_columns;  ///< one per DoF, in order
  std::vector<std::string> velocity_columns;  ///< empty, or one per DoF
  std::string time_column;                    ///< empty: use sampling_period
  double sampling_period = 0.0;               ///< [s], used when time_column is empty
  double velocity_scale = 1.0;                ///< velocity columns are multiplied by this
                                              ///< (e.g. 200 for per-sample velocities at 200 Hz)
  int min_samples = 4;                        ///< fewer rows is an error

  /// Empty when valid, else the reason.
  std::string validate() const;
};

/// Reads one file. Throws tandem::Error naming file, line and reason on a missing column, a
/// non-finite or unparsable value, a ragged row, non-increasing time or too few samples.
Demonstration load_demonstration_csv(const std::string& path, const CsvSchema& schema);

/// Reads several files; all or nothing (the first bad file throws and nothing is returned).
std::vector<Demonstration> load_demonstrations(const std::vector<std::string>& paths,
                                               const CsvSchema& schema);

/// Velocity estimate from positions on a possibly non-uniform time grid: the second-order
/// central difference (three-point Lagrange derivative) inside, second-order one-sided
/// differences at both ends. Exact for quadratics. T ≥ 3 rows.
Eigen::MatrixXd estimate_velocity(const Eigen::VectorXd& time, const Eigen::MatrixXd& position);

}  // namespace tandem::io
