// `tandem train`, `predict`, `inspect` and `synth-handover` end to end, their --help, and their
// exit codes on bad input.
#include <gtest/gtest.h>

#include <cmath>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "model_fixture.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/transport/daemon_settings.hpp"

using tandem::test::TempFile;

namespace {
using Result = tandem::test::CliResult;
Result run(const std::string& args) { return tandem::test::run_cli(args); }

// The training flags of the one-task models below: small and quick.
// Fixed step cost constants: N does not depend on how busy the machine is (StepCostFlags below
// tests the measured default).
const std::string kCheap = " --budget-us 300 --max-points 20 --gpmp-grid 20 --restarts 1 --step-cost fixed";

// Writes the synthetic hand-over manifest's first task alone to `man`.
void write_one_task_manifest(const TempFile& man) {
  tandem::io::Manifest m = tandem::io::load_manifest(tandem::test::synthetic_manifest());
  m.tasks.resize(1);
  tandem::io::save_manifest(m, man.path());
}

// Trains that one task with kCheap and `flags` into `model` (the training must succeed) and
// loads it.
tandem::model::Bundle train_one_task(const TempFile& man, const TempFile& model, const std::string& flags) {
  write_one_task_manifest(man);
  const Result r = run("train " + man.path() + " -o " + model.path() + kCheap + flags);
  EXPECT_EQ(r.code, 0) << r.output;
  return tandem::model::load_bundle(model.path());
}

// `tandem predict` of a model's first task on a shipped hand-over into `out`.
Result predict_handover(const TempFile& model, const tandem::model::Bundle& b, const TempFile& out) {
  return run("predict " + model.path() + " " + tandem::test::data_dir() + "/synthetic_handover/handover_low_03.csv --task " +
             b.tasks[0].label + " --time-column t_s -o " + out.path());
}
}  // namespace

TEST(ModelCli, EveryCommandHasHelp) {
  for (const char* c : {"train", "predict", "inspect", "synth-handover"}) {
    const Result r = run(std::string(c) + " --help");
    EXPECT_EQ(r.code, 0) << c;
    EXPECT_NE(r.output.find("Usage"), std::string::npos) << r.output;
  }
}

TEST(ModelCli, TrainPredictInspect) {
  TempFile model("m.json", ""), out("o.csv", "");
  const std::string data = tandem::test::data_dir() + "/synthetic_handover";
  Result r = run("train " + tandem::test::synthetic_manifest() + " -o " + model.path() +
                 " --budget-us 3000 --max-points 40 --gpmp-grid 30 --restarts 1");  // N = 40 at any speed
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("handover_mid"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(step cost measured on this machine)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("recognizer: 2 tasks one-vs-rest, "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("recognizer settings chosen by leave-one-out over the 16 training streams"), std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("["), std::string::npos) << "no progress bar when stderr is not a terminal";
  r = run("predict " + model.path() + " " + data + "/handover_low_03.csv --task handover_low --time-column t_s -o " + out.path());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(out.path());
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("step,time_s,yumi_joint_1_r_mean,yumi_joint_1_r_sd,", 0), 0u) << header;
  EXPECT_NE(header.find("innovation_hand_z,log_lik,status,out_of_support,jitter"), std::string::npos);
  int rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  }
  EXPECT_GT(rows, 40);
  r = run("recognize " + data + "/handover_low_03.csv --recognizer " + model.path() +
          " --columns hand_x,hand_y,hand_z --time-column t_s");  // the model's own recognizer
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("handover_low: eta "), std::string::npos) << r.output;
  r = run("inspect " + model.path());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* s : {"schema version 2", "task 'handover_low'", "N_f = ", "measured here", "yumi_joint_6_r", "loaded and checked in",
                        "recognizer: 2 tasks one-vs-rest (Laplace GP classifiers), 16 training windows",
                        "settings: chosen by leave-one-out over the 16 training streams"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s << "\n" << r.output;
}

// A one-task manifest gives a model without a recognizer, and both train and inspect say so;
// --no-recognizer leaves it out of a two-task model.
TEST(ModelCli, RecognizerOnlyForTwoOrMoreTasks) {
  TempFile man("manifest.json", ""), model("m.json", "");
  write_one_task_manifest(man);
  Result r = run("train " + man.path() + " -o " + model.path() + kCheap);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("recognizer: none (one task, nothing to recognise)"), std::string::npos) << r.output;
  r = run("inspect " + model.path());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("recognizer: none (one task: nothing to recognise"), std::string::npos) << r.output;
  EXPECT_EQ(tandem::recognise::load_model(model.path()).recognizer, nullptr);
  r = run("train " + tandem::test::synthetic_manifest() + " -o " + model.path() + kCheap + " --no-recognizer");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("recognizer: none (--no-recognizer)"), std::string::npos) << r.output;
  r = run("inspect " + model.path());
  EXPECT_NE(r.output.find("trained without one: tandemd needs --task LABEL"), std::string::npos) << r.output;
  r = run("recognize " + tandem::test::data_dir() + "/synthetic_handover/handover_low_03.csv --recognizer " +
          model.path() + " --columns hand_x,hand_y,hand_z --time-column t_s");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("is a model without a task recognizer"), std::string::npos) << r.output;
  r = run("train " + tandem::test::synthetic_manifest() + " -o " + model.path() + " --recognizer-threshold 0.4");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("decision threshold must be in (0.5, 1)"), std::string::npos) << r.output;
}

TEST(ModelCli, BadInputsExitWithTheirCode) {
  TempFile bad_manifest("m.json", "{\"tandem_manifest\": 1, \"tasks\": []}");
  Result r = run("train " + bad_manifest.path() + " -o /dev/null");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find(bad_manifest.path() + ": manifest: sampling_period: required field missing"), std::string::npos)
      << r.output;
  TempFile not_model("x.json", "{\"format\": \"tandem-model\", \"schema_version\": 9}");
  r = run("inspect " + not_model.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("version 9 is not supported"), std::string::npos) << r.output;
  r = run("train " + tandem::test::synthetic_manifest() + " -o /dev/null --budget-us -3");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("train " + tandem::test::synthetic_manifest() + " -o /dev/null --state torques");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("train " + tandem::test::synthetic_manifest() + " -o /dev/null --budget-us 1 --restarts 1");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("too small"), std::string::npos) << r.output;
}

// The gate flags of `tandem predict` and `tandem evaluate` are tandemd's settings (gate_flags.hpp):
// the flag, help line and rule of the settings table, and a value the rule refuses is a usage
// error naming it that changes nothing.
TEST(ModelCli, GateFlagsAreTandemdsSettings) {
  const std::string m = tandem::test::synthetic_manifest();
  const std::vector<std::pair<std::string, std::vector<const char*>>> commands = {
      {"predict " + m + " " + m + " -o /dev/null",
       {"gate_false_alarm", "gate_reacquire_s", "gate_jump_factor", "gate_phase_slip"}},
      {"evaluate --quick --no-plots -o /dev/null", {"gate_false_alarm", "gate_phase_slip"}}};
  for (const auto& [cmd, keys] : commands) {
    const std::string sub = cmd.substr(0, cmd.find(' '));
    const Result help = run(sub + " --help");
    ASSERT_EQ(help.code, 0) << help.output;
    for (const char* key : keys) {
      const tandem::transport::DaemonSetting* s = tandem::transport::find_daemon_setting(key);
      ASSERT_NE(s, nullptr) << key;
      EXPECT_NE(help.output.find(s->flag() + " FLOAT:" + s->rule), std::string::npos) << sub << " " << key << help.output;
      EXPECT_NE(help.output.find(std::string(s->help) + " (as tandemd's " + key + ")"), std::string::npos)
          << sub << " " << key;
      for (const char* bad : {"-0.5", "1e7", "nan"}) {
        const Result r = run(cmd + " " + s->flag() + " " + bad);
        EXPECT_EQ(r.code, 2) << sub << " " << key << " " << bad << ": " << r.output;
        EXPECT_NE(r.output.find(s->flag() + ": must be " + s->rule), std::string::npos) << r.output;
      }
    }
  }
}

// `tandem train --progressive N --progressive-ratio R` stores the progressive update in every
// task of the model (docs/filter.md), `predict` runs it; a bad N is a usage error.
TEST(ModelCli, RateNoiseFlagMakesThePhaseRateARandomWalk) {
  TempFile man("manifest.json", ""), model("m.json", ""), model2("m2.json", ""), model0("m0.json", ""),
      model_default("md.json", "");
  write_one_task_manifest(man);
  Result r = run("train " + man.path() + " -o " + model.path() + kCheap + " --rate-noise 0.5");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run("train " + man.path() + " -o " + model2.path() + kCheap + " --rate-noise 1");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run("train " + man.path() + " -o " + model0.path() + kCheap + " --rate-noise 0");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run("train " + man.path() + " -o " + model_default.path() + kCheap);
  ASSERT_EQ(r.code, 0) << r.output;
  const tandem::model::Bundle b = tandem::model::load_bundle(model.path()), b2 = tandem::model::load_bundle(model2.path()),
                              b0 = tandem::model::load_bundle(model0.path()),
                              bd = tandem::model::load_bundle(model_default.path());
  const int ir = b.layout.rate_index();
  ASSERT_GE(ir, 0);
  // The rate's output of f (its next value) has the noise sd X·ρ̄·√ρ̄ per step: after the 1/ρ̄
  // steps of a mean motion the walk's variance is (X ρ̄)² (the demonstrations' own noise of a
  // constant rate is far below it). Same data, twice the flag: exactly twice the sd; and about
  // 0.5·ρ̄^1.5 for m_0's rate ρ̄ (the mean rate of the demonstrations, each weighted once rather
  // than by its length as in training).
  const double ls = b.tasks[0].filter->f().hyper().log_sn(ir), ls2 = b2.tasks[0].filter->f().hyper().log_sn(ir);
  EXPECT_NEAR(ls2 - ls, std::log(2.0), 1e-12);
  const double rbar = b.tasks[0].initial_mean(ir);
  EXPECT_NEAR(std::exp(ls) / (0.5 * rbar * std::sqrt(rbar)), 1.0, 0.2);
  EXPECT_NE(b.provenance.command.find("--rate-noise 0.5"), std::string::npos) << b.provenance.command;
  // The file records the walk (TaskModel::rate_walk); 0 is a constant rate, the default 0.2.
  EXPECT_EQ(b.tasks[0].rate_walk, 0.5);
  EXPECT_EQ(b0.tasks[0].rate_walk, 0.0);
  EXPECT_LT(b0.tasks[0].filter->f().hyper().log_sn(ir), ls - 3.0);
  EXPECT_EQ(bd.tasks[0].rate_walk, tandem::model::kDefaultRateWalk);
  EXPECT_NEAR(bd.tasks[0].filter->f().hyper().log_sn(ir) - ls, std::log(tandem::model::kDefaultRateWalk / 0.5), 1e-12);
  r = run("train " + man.path() + " -o /dev/null" + kCheap + " --rate-noise -0.1");
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST(ModelCli, ProgressiveFlagIsStoredInTheModel) {
  TempFile man("manifest.json", ""), model("m.json", ""), out("o.csv", "");
  const tandem::model::Bundle b = train_one_task(man, model, " --progressive 3 --progressive-ratio 2.5");
  ASSERT_EQ(b.tasks.size(), 1u);
  EXPECT_EQ(b.tasks[0].filter->progressive().max_steps, 3);
  EXPECT_EQ(b.tasks[0].filter->progressive().ratio, 2.5);
  EXPECT_NE(b.provenance.command.find("--progressive 3"), std::string::npos) << b.provenance.command;
  Result r = predict_handover(model, b, out);
  EXPECT_EQ(r.code, 0) << r.output;
  r = run("train " + man.path() + " -o /dev/null" + kCheap + " --progressive 0");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("train " + man.path() + " -o /dev/null" + kCheap + " --progressive-ratio -1");
  EXPECT_EQ(r.code, 2) << r.output;
}

// `tandem train --rate-modes X --rate-modes-switch UP DOWN` stores the IMM over two rate modes in
// the model (docs/filter.md "Rate modes"); inspect prints it, predict runs it; a changing walk
// below the steady one is refused.
TEST(ModelCli, RateModesFlagStoresTheImmAndPredictRunsIt) {
  TempFile man("manifest.json", ""), model("m.json", ""), out("o.csv", "");
  const tandem::model::Bundle b = train_one_task(man, model, " --rate-modes 1.2 --rate-modes-switch 2 5");
  const tandem::filter::RateModes& rm = b.tasks[0].filter->rate_modes();
  ASSERT_EQ(rm.count, 2);
  EXPECT_EQ(rm.rate_index, b.layout.rate_index());
  EXPECT_EQ(rm.walk[0], tandem::model::kDefaultRateWalk);
  EXPECT_EQ(rm.walk[1], 1.2);
  // Switching rates per mean motion: per step 1 − e^{−2ρ̄} and 1 − e^{−5ρ̄} for the training
  // pool's mean rate ρ̄, about m_0's (each demonstration weighted once there).
  const double rbar = -std::log1p(-rm.transition[0][1]) / 2.0;
  EXPECT_NEAR(rbar / b.tasks[0].initial_mean(b.layout.rate_index()), 1.0, 0.2);
  EXPECT_NEAR(rm.transition[1][0], -std::expm1(-5.0 * rbar), 1e-12);
  EXPECT_NE(b.provenance.command.find("--rate-modes 1.2"), std::string::npos) << b.provenance.command;
  Result r = run("inspect " + model.path());
  EXPECT_NE(r.output.find("rate modes (IMM): 2 modes"), std::string::npos) << r.output;
  r = predict_handover(model, b, out);
  EXPECT_EQ(r.code, 0) << r.output;
  // The output names the modes' probabilities, and every row's sum to 1.
  std::ifstream csv(out.path());
  std::string header, row;
  std::getline(csv, header);
  EXPECT_NE(header.find(",nis,mode_0_p,mode_1_p"), std::string::npos) << header;
  int rows = 0;
  while (std::getline(csv, row)) {
    const size_t b1 = row.rfind(','), b0 = row.rfind(',', b1 - 1);
    EXPECT_NEAR(std::stod(row.substr(b0 + 1, b1 - b0 - 1)) + std::stod(row.substr(b1 + 1)), 1.0, 1e-6) << row;
    ++rows;
  }
  EXPECT_GT(rows, 10);
  r = run("train " + man.path() + " -o /dev/null" + kCheap + " --rate-modes 0.1");  // below --rate-noise 0.2
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("--rate-modes"), std::string::npos) << r.output;
  r = run("train " + man.path() + " -o /dev/null" + kCheap + " --rate-modes 1 --rate-modes-switch 0 4");
  EXPECT_NE(r.code, 0) << r.output;
}

TEST(ModelCli, StepCostFlags) {
  TempFile man("one.json", ""), model("m.json", "");
  write_one_task_manifest(man);
  const std::string cheap = " --budget-us 1000000 --max-points 20 --gpmp-grid 20 --restarts 1";
  Result r = run("train " + man.path() + " -o " + model.path() + cheap);  // default: measured
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(tandem::test::read_file(model.path()));
  ASSERT_TRUE(j["tasks"][0].contains("step_cost")) << r.output;
  EXPECT_GE(j["tasks"][0]["step_cost"]["samples"].size(), 3u);  // N = 10 and 20, then anchors
  EXPECT_NE(j["provenance"]["command"].get<std::string>().find("--step-cost measure"), std::string::npos);
  r = run("inspect " + model.path());
  EXPECT_NE(r.output.find("step cost model measured at training: "), std::string::npos) << r.output;
  for (const char* fixed : {" --step-cost fixed", " --ns-per-flop 0.05", " --ns-per-exp 2 --step-cost fixed"}) {
    r = run("train " + man.path() + " -o " + model.path() + cheap + fixed);
    ASSERT_EQ(r.code, 0) << fixed << r.output;
    EXPECT_NE(r.output.find("(fixed step cost constants)"), std::string::npos) << r.output;
    j = nlohmann::json::parse(tandem::test::read_file(model.path()));
    EXPECT_FALSE(j["tasks"][0].contains("step_cost")) << fixed;
    EXPECT_NE(j["provenance"]["command"].get<std::string>().find("--ns-per-flop"), std::string::npos);
  }
  r = run("inspect " + model.path());
  EXPECT_NE(r.output.find("step cost model: fixed constants 0.08 ns/flop, 2 ns/exp"), std::string::npos) << r.output;
  r = run("train " + man.path() + " -o /dev/null" + cheap + " --step-cost measure --ns-per-flop 0.1");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--step-cost measure contradicts"), std::string::npos) << r.output;
  r = run("train " + man.path() + " -o /dev/null" + cheap + " --step-cost sometimes");
  EXPECT_NE(r.code, 0);
}
