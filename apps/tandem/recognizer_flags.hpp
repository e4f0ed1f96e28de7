#pragma once
// The task recognizer's training options as command-line flags, shared by `tandem train` (with
// the prefix "recognizer-") and `tandem recognizer-train` (no prefix), so both spell and check
// them the same way (docs/cli.md).
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::cli {

struct RecognizerFlags {
  recognise::RecognizerOptions options;
  double window_seconds = 0.0;  ///< > 0: nominal window in seconds instead of a fraction
  /// The flags of the settings the search chooses (window, window-seconds, relative, min-step,
  /// min-progress): when none is given, the settings are searched (RecognizerOptions::search).
  std::vector<CLI::Option*> searched;

  /// The options with --window-seconds applied, searched when no searched flag was given.
  recognise::RecognizerOptions resolved() const {
    recognise::RecognizerOptions o = options;
    o.search = true;
    for (const CLI::Option* opt : searched) o.search = o.search && opt->count() == 0;
    if (window_seconds > 0.0) {
      o.features.unit = recognise::WindowUnit::seconds;
      o.features.length = window_seconds;
    }
    return o;
  }
};

/// Registers --<prefix>window, --<prefix>window-seconds, --<prefix>points,
/// --<prefix>path-quantile, --<prefix>min-step, --<prefix>relative, --<prefix>prefix-fills,
/// --<prefix>point-fills, --<prefix>partial-classifiers, --<prefix>later-window, --<prefix>threshold, --<prefix>release and --<prefix>min-progress on
/// `c`.
inline void add_recognizer_flags(CLI::App* c, RecognizerFlags& f, const std::string& prefix) {
  const std::string p = "--" + prefix;
  const char* searched = " (given: no search of the window, frame, dead band and min-progress)";
  f.searched.push_back(c->add_option(p + "window", f.options.features.length,
                                     std::string("recognizer: nominal window as a fraction of the median demonstration "
                                                 "duration") + searched)
                           ->check(CLI::Range(0.0, 1.0)));
  f.searched.push_back(c->add_option(p + "window-seconds", f.window_seconds,
                                     "recognizer: nominal window in seconds (instead of the fraction)")
                           ->check(CLI::PositiveNumber));
  c->add_option(p + "points", f.options.features.points, "recognizer: feature points in the window")
      ->check(CLI::Range(2, 1000));
  c->add_option(p + "path-quantile", f.options.features.path_quantile,
                "recognizer: window path length = this quantile of the training paths within the "
                "nominal window")
      ->check(CLI::Range(0.0, 1.0));
  f.searched.push_back(c->add_option(p + "min-step", f.options.features.min_step,
                "recognizer: dead band, a sample adds to the window's path only when this far from "
                "the last counted one [observation units]")
      ->check(CLI::NonNegativeNumber));
  f.searched.push_back(c->add_flag(p + "relative", f.options.features.relative_to_start,
                                   "recognizer: features relative to the first sample"));
  c->add_option(p + "prefix-fills", f.options.prefix_fills,
                "recognizer: also train on each stream's beginning at these window fills, in (0, 1), "
                "comma-separated, e.g. 0.25,0.5,0.75 (earlier decisions; docs/recognition.md \"Early windows\")")
      ->delimiter(',');
  c->add_flag(p + "point-fills", f.options.point_fills,
              "recognizer: also train on each stream's beginning where the window reaches each of its inner "
              "feature points (earlier decisions; docs/recognition.md \"Early windows\")");
  c->add_flag(p + "partial-classifiers", f.options.partial_classifiers,
              "recognizer: beside the complete windows' classifiers, a set for partly filled windows (trained on "
              "the streams' beginnings at the window's feature points), used while it fills (docs/recognition.md "
              "\"Early windows\")");
  c->add_option(p + "later-window", f.options.later_offset,
                "recognizer: > 0, a second window with its own classifiers, starting where the first has counted "
                "this fraction of its path; it decides where the first has not, and overrides it once complete (docs/recognition.md "
                "\"A later window\"); 0: none")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  c->add_option(p + "threshold", f.options.decision.threshold,
                "recognizer: decision threshold on eta, in (0.5, 1)");
  c->add_option(p + "release", f.options.decision.release,
                "recognizer: hysteresis, keep a decided task while eta >= this");
  f.searched.push_back(c->add_option(p + "min-progress", f.options.decision.min_progress,
                                     "recognizer: no decision before the window is this full, in [0, 1]"));
}

}  // namespace tandem::cli
