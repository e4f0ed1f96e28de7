#pragma once
/// @file
/// The training manifest: which CSV files hold paired human/robot demonstrations, which
/// columns are the human observation and the robot joints, the task of each file and the
/// sampling period (docs/model.md, "Manifest").
///
/// Format: a JSON object
///   {
///     "tandem_manifest": 1,
///     "sampling_period": 0.04,          // [s], the model's step; rows this far apart, unless
///     "time_column": "t_s",             //   a time column (optional) gives their times
///     "human": {"columns": ["hand_x", "hand_y", "hand_z"], "unit": "m"},
///     "robot": {"columns": ["q1", ...], "names": ["yumi_joint_1_r", ...], "unit": "rad"},
///     "tasks": [{"label": "handover", "files": ["demo01.csv", ...]}, ...]
///   }
/// "names" (optional) renames the robot columns to the joint names the model file carries
/// (URDF joint names); "unit" defaults to "m" (human) and "rad" (robot). File paths are
/// relative to the manifest's folder. Every field is checked; an unknown field is an error
/// ("comment" is allowed at the top level), read by the strict reader (core/json_reader.hpp).
///
/// A task file may also be an LCM log recorded with lcm-logger (detected by its magic, not its
/// name) holding tandem's human_pose_t and robot_joint_state_t messages; then an optional
///     "lcm": {"human_channel": "TANDEM_HUMAN_POSE", "robot_channel": "TANDEM_ROBOT_STATE",
///             "source_id": -1, "robot_indices": [0, 1, ...]}
/// says where to read (robot_indices: one index into robot_joint_state_t.position per robot
/// column, default 0, 1, … ; the human is the pose's x, y, z, so 3 human columns). The log's
/// poses give the times (utime), the robot state is interpolated at them
/// (tandem/io/lcm_log.hpp).

#include <string>
#include <vector>

#include "tandem/io/demonstration.hpp"
#include "tandem/io/lcm_log.hpp"

namespace tandem::io {

struct ManifestTask {
  std::string label;
  std::vector<std::string> files;  ///< resolved paths
};

struct Manifest {
  std::string path;  ///< the manifest file itself
  std::vector<std::string> human_columns, human_names;  ///< names default to the columns
  std::vector<std::string> robot_columns, robot_names;
  std::string human_unit = "m", robot_unit = "rad";
  std::string time_column;       ///< empty: rows are sampling_period apart
  double sampling_period = 0.0;  ///< [s], required: the model's step (with a time column too)
  std::vector<ManifestTask> tasks;
  io::LcmLogSchema lcm;       ///< for task files that are LCM logs (names filled from above)
  bool lcm_given = false;        ///< the manifest had an "lcm" block
};

/// Reads and checks a manifest. Throws tandem::Error "<path>: manifest: <field>: <reason>".
Manifest load_manifest(const std::string& path);

/// Writes a manifest (paths written relative to the manifest's folder when they lie inside it).
void save_manifest(const Manifest& m, const std::string& path);

/// The paired demonstrations of one task, human and robot from the same files, in file order.
struct PairedDemonstrations {
  std::vector<io::Demonstration> human, robot;
};

/// Loads the files of task `t`. Robot DoFs carry the manifest's robot names. All or nothing.
PairedDemonstrations load_task(const Manifest& m, int t);

}  // namespace tandem::io
