// `tandem gpmp`: fit GP movement primitives to demonstration CSVs and write the mean and the
// 95 % band of a new demonstration on a phase grid.
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "tandem/core/error.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/learn/gpmp.hpp"

namespace tandem::cli {
namespace {

struct GpmpArgs {
  std::vector<std::string> files;
  io::CsvSchema schema;
  learn::GpmpOptions options;
  int points = 100;
  std::string out;
};

int run_gpmp(const GpmpArgs& a) {
  const auto demos = io::load_demonstrations(a.files, a.schema);
  learn::GpmpReport report;
  const auto mp = learn::MovementPrimitive::fit(demos, a.options, &report);
  const learn::Retrieval r = mp.retrieve(a.points);

  std::ofstream out(a.out);
  require(static_cast<bool>(out), "cannot write '" + a.out + "'");
  out << std::setprecision(10) << "phase,time_s";
  for (const auto& n : mp.dofs())
    out << "," << n << "_mean," << n << "_lo95," << n << "_hi95," << n << "_sd_latent," << n
        << "_vel_mean," << n << "_vel_sd";
  out << "\n";
  for (int k = 0; k < a.points; ++k) {
    out << r.phase(k) << "," << r.time(k);
    for (int c = 0; c < mp.n_dof(); ++c) {
      const double sd = std::sqrt(r.pos_var(k, c) + r.pos_noise_var(c));
      out << "," << r.pos(k, c) << "," << r.pos(k, c) - 1.959963984540054 * sd << ","
          << r.pos(k, c) + 1.959963984540054 * sd << "," << std::sqrt(r.pos_var(k, c)) << ","
          << r.vel(k, c) << "," << std::sqrt(r.vel_var(k, c));
    }
    out << "\n";
  }
  require(static_cast<bool>(out), "error while writing '" + a.out + "'");

  std::cout << "gpmp: " << demos.size() << " demonstrations, grid " << report.grid
            << ", mean duration " << mp.duration() << " s -> " << a.out << "\n";
  for (int c = 0; c < mp.n_dof(); ++c) {
    const auto& h = mp.dof(c).hyper();
    std::cout << "  " << mp.dofs()[static_cast<size_t>(c)] << ": ell " << std::exp(h.log_ell)
              << " (phase), sigma0 " << std::exp(h.log_sf) << ", sigma_y " << std::exp(h.log_sn_pos)
              << ", sigma_d " << std::exp(h.log_sn_vel) << ", nlml " << report.nlml[static_cast<size_t>(c)]
              << "\n";
  }
  return 0;
}

}  // namespace

Runner add_gpmp_command(CLI::App& app) {
  auto a = std::make_shared<GpmpArgs>();
  CLI::App* c = app.add_subcommand(
      "gpmp", "Fit GP movement primitives (positions + velocities) to demonstration CSVs and write "
              "the mean and 95 % band on a phase grid to CSV");
  c->add_option("files", a->files, "demonstration CSV files (one per demonstration)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--columns", a->schema.position_columns, "position columns, one per DoF")
      ->required()
      ->delimiter(',');
  c->add_option("--velocity-columns", a->schema.velocity_columns,
                "velocity columns (default: estimated by finite differences)")
      ->delimiter(',');
  c->add_option("--time-column", a->schema.time_column, "time column [s]");
  c->add_option("--period", a->schema.sampling_period, "sampling period [s] when no time column")
      ->check(CLI::PositiveNumber);
  c->add_option("--velocity-scale", a->schema.velocity_scale,
                "factor applied to velocity columns (e.g. 200 for per-sample velocities at 200 Hz)");
  c->add_option("--grid", a->options.grid, "training phase grid (0: median demonstration length)")
      ->check(CLI::NonNegativeNumber);
  c->add_flag("!--no-velocity", a->options.use_velocity, "fit positions only");
  c->add_option("--points", a->points, "output phase grid size")->check(CLI::Range(2, 100000));
  c->add_option("-o,--out", a->out, "output CSV")->required();
  return [a] { return run_gpmp(*a); };
}

}  // namespace tandem::cli
