#pragma once
// Sub-commands of the `tandem` command-line tool. Each registers its options on the CLI11 app
// and returns the function that runs it (exit code 0 = success, 1 = failure; see docs/cli.md).
#include <CLI/CLI.hpp>
#include <functional>

namespace tandem::cli {
using Runner = std::function<int()>;
Runner add_gpmp_command(CLI::App& app);
Runner add_train_command(CLI::App& app);
Runner add_predict_command(CLI::App& app);
Runner add_inspect_command(CLI::App& app);
Runner add_synthetic_command(CLI::App& app);
Runner add_recognizer_train_command(CLI::App& app);
Runner add_recognize_command(CLI::App& app);
Runner add_replay_command(CLI::App& app);
Runner add_evaluate_command(CLI::App& app);
}  // namespace tandem::cli
