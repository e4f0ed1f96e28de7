// `tandem synth-handover`: write the synthetic YuMi hand-over demonstrations and their manifest.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/synthetic_handover.hpp"

namespace tandem::cli {

Runner add_synthetic_command(CLI::App& app) {
  struct Args {
    eval::SyntheticHandoverOptions o;
    std::string out;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand(
      "synth-handover", "Generate synthetic YuMi hand-over demonstrations (hand xyz + right-arm "
                        "joints, 2 tasks) as CSV files and a manifest (docs/model.md)");
  c->add_option("-o,--out", a->out, "output folder")->required();
  c->add_option("--demos", a->o.demos_per_task, "demonstrations per task")->check(CLI::Range(2, 1000));
  c->add_option("--seed", a->o.seed, "random seed");
  c->add_option("--period", a->o.period, "sampling period [s]")->check(CLI::Range(0.001, 0.5));
  return [a] {
    const auto demos = eval::generate_synthetic_handover(a->o);
    const std::string m = eval::write_synthetic_handover(demos, a->o, a->out);
    std::cout << "synth-handover: " << demos.size() << " demonstrations -> " << m << "\n";
    return 0;
  };
}

}  // namespace tandem::cli
