// tandem: command-line front end over the tandem library. Exit codes: 0 success, 1 the command
// failed (bad input file, numerical failure), 2 usage error (unknown flag, bad flag value).
#include <iostream>

#include "commands.hpp"
#include "tandem/core/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tandem: learn, run and inspect GP models of human-robot interaction"};
  app.set_version_flag("--version", std::string("tandem ") + TANDEM_VERSION);
  app.require_subcommand(1);
  auto gpmp = tandem::cli::add_gpmp_command(app);
  auto train = tandem::cli::add_train_command(app);
  auto predict = tandem::cli::add_predict_command(app);
  auto inspect = tandem::cli::add_inspect_command(app);
  auto synth = tandem::cli::add_synthetic_command(app);
  auto recognizer_train = tandem::cli::add_recognizer_train_command(app);
  auto recognize = tandem::cli::add_recognize_command(app);
  auto replay = tandem::cli::add_replay_command(app);
  auto evaluate = tandem::cli::add_evaluate_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  try {
    if (app.got_subcommand("gpmp")) return gpmp();
    if (app.got_subcommand("train")) return train();
    if (app.got_subcommand("predict")) return predict();
    if (app.got_subcommand("inspect")) return inspect();
    if (app.got_subcommand("synth-handover")) return synth();
    if (app.got_subcommand("recognizer-train")) return recognizer_train();
    if (app.got_subcommand("recognize")) return recognize();
    if (app.got_subcommand("replay")) return replay();
    if (app.got_subcommand("evaluate")) return evaluate();
  } catch (const tandem::Error& e) {
    std::cerr << "tandem: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "tandem: internal error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
