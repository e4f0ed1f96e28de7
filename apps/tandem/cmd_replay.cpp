// `tandem replay`: a recorded human (CSV) sent as human_pose_t messages in real time.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "tandem/core/error.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/transport/pose_replay.hpp"

namespace tandem::cli {
namespace {

struct ReplayArgs {
  std::string input, time_column;
  std::vector<std::string> columns{"human_x", "human_y", "human_z"};
  double period = 0.0;
  transport::ReplayOptions opt;
};

int run_replay(ReplayArgs& a) {
  require(a.columns.size() == 3, "--columns must name 3 position columns (x, y, z in metres)");
  io::CsvSchema schema;
  schema.position_columns = a.columns;
  schema.time_column = a.time_column;
  schema.sampling_period = a.period > 0 ? a.period : 0.01;
  schema.min_samples = 3;
  const io::Demonstration d = io::load_demonstration_csv(a.input, schema);
  // Resampled to a uniform grid (a time column may be uneven); rows are then opt.period apart.
  a.opt.period = schema.sampling_period;
  if (!a.time_column.empty() && d.time.size() > 1)
    a.opt.period = (d.time(d.time.size() - 1) - d.time(0)) / static_cast<double>(d.time.size() - 1);
  const Eigen::MatrixXd rows = model::resample(d, a.opt.period);
  const transport::ReplayReport r = transport::replay_poses(rows, a.opt);
  std::cout << "replay: sent " << r.sent << " poses on " << a.opt.channel << " in " << r.duration_s
            << " s (worst lateness " << r.max_lateness_us << " us)\n";
  return 0;
}

}  // namespace

Runner add_replay_command(CLI::App& app) {
  auto a = std::make_shared<ReplayArgs>();
  CLI::App* c = app.add_subcommand("replay", "Send a recorded human (CSV) as tandem human_pose_t messages over LCM "
                                             "in real time, as a tracker would");
  c->add_option("human", a->input, "human CSV")->required()->check(CLI::ExistingFile);
  c->add_option("--columns", a->columns, "x,y,z position columns [m]")->delimiter(',')->capture_default_str();
  c->add_option("--time-column", a->time_column, "time column [s] (default: rows --period apart)");
  c->add_option("--period", a->period, "row period [s] when there is no time column (default 0.01)")
      ->check(CLI::PositiveNumber);
  c->add_option("--speed", a->opt.speed, "replay speed factor (2 = twice as fast)")
      ->check(CLI::PositiveNumber)->capture_default_str();
  c->add_option("--sigma", a->opt.sigma, "position sd per axis sent as the pose covariance [m]")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  c->add_option("--lead-in", a->opt.lead_in_s, "wait before the first pose [s]")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  c->add_option("--lcm-url", a->opt.lcm_url)->capture_default_str();
  c->add_option("--channel", a->opt.channel)->capture_default_str();
  c->add_option("--source-id", a->opt.source_id)->capture_default_str();
  return [a] { return run_replay(*a); };
}

}  // namespace tandem::cli
