#include "tandem/transport/daemon_settings.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <utility>

#include "tandem/runtime/preview_planner.hpp"

namespace tandem::transport {
namespace {

// A setting of the field `ref` returns (a lambda DaemonConfig& → T&), with its rule.
template <class F, class G = std::nullptr_t>
DaemonSetting field(const char* key, const char* help, F ref, const char* rule = "", G ok = nullptr,
                    const char* old_flag = nullptr) {
  using T = std::remove_reference_t<std::invoke_result_t<F, DaemonConfig&>>;
  SettingField<T> f{ref, nullptr};
  if constexpr (!std::is_same_v<G, std::nullptr_t>) f.ok = ok;
  return DaemonSetting{key, help, rule, f, old_flag};
}

// An enumerated setting: `values[i]` is spelled `names[i]`.
template <class F, class E>
DaemonSetting choice(const char* key, const char* help, F ref, std::vector<std::pair<const char*, E>> values) {
  SettingChoice c;
  std::vector<E> es;
  for (const auto& [n, e] : values) {
    c.names.push_back(n);
    es.push_back(e);
  }
  c.get = [ref, es](const DaemonConfig& cfg) {
    const E v = ref(const_cast<DaemonConfig&>(cfg));  // read only
    std::size_t i = 0;
    while (i + 1 < es.size() && es[i] != v) ++i;
    return i;
  };
  c.set = [ref, es](DaemonConfig& cfg, std::size_t i) { ref(cfg) = es[i]; };
  return DaemonSetting{key, help, "", c, nullptr};
}

bool non_empty(const std::string& v, const DaemonConfig&) { return !v.empty(); }

// The json value of a setting, as written in a file.
nlohmann::json json_value(const DaemonSetting& s, const DaemonConfig& c) {
  return std::visit(
      [&](const auto& a) -> nlohmann::json {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SettingChoice>)
          return a.names[a.get(c)];
        else
          return a.ref(const_cast<DaemonConfig&>(c));  // read only
      },
      s.access);
}

template <class T>
bool finite(const T& v) {
  if constexpr (std::is_same_v<T, double>) return std::isfinite(v);
  if constexpr (std::is_same_v<T, std::array<double, 3>> || std::is_same_v<T, std::array<double, 14>>) {
    for (double x : v)
      if (!std::isfinite(x)) return false;
  }
  return true;
}

// "in (0, 5000]", else the type's own words ("3 numbers" before the rule of an array).
std::string valid_values(const DaemonSetting& s) {
  const bool array = std::holds_alternative<SettingField<std::array<double, 3>>>(s.access) ||
                     std::holds_alternative<SettingField<std::array<double, 14>>>(s.access);
  if (*s.rule && !array) return s.rule;
  const std::string type = std::visit(
      [](const auto& a) -> std::string {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SettingChoice>) {
          std::string t;
          for (std::size_t i = 0; i < a.names.size(); ++i)
            t += (i == 0 ? "" : i + 1 == a.names.size() ? " or " : ", ") + std::string("`\"") + a.names[i] + "\"`";
          return t;
        } else if constexpr (std::is_same_v<A, SettingField<bool>>) {
          return "true or false";
        } else if constexpr (std::is_same_v<A, SettingField<std::string>>) {
          return "any text";
        } else if constexpr (std::is_same_v<A, SettingField<std::array<double, 3>>>) {
          return "3 numbers";
        } else if constexpr (std::is_same_v<A, SettingField<std::array<double, 14>>>) {
          return "14 numbers";
        } else {
          return "any";
        }
      },
      s.access);
  return *s.rule ? type + ", " + s.rule : type;
}

}  // namespace

std::string DaemonSetting::flag() const {
  std::string f = std::string("--") + key;
  for (char& ch : f)
    if (ch == '_') ch = '-';
  return f;
}

std::string DaemonSetting::value_text(const DaemonConfig& c) const { return json_value(*this, c).dump(); }

std::string DaemonSetting::check(const DaemonConfig& c) const {
  return std::visit(
      [&](const auto& a) -> std::string {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SettingChoice>) {
          return "";  // an enum holds one of its values
        } else {
          const auto& v = a.ref(const_cast<DaemonConfig&>(c));  // read only
          if (!finite(v)) return "must be finite";
          if (a.ok && !a.ok(v, c)) return std::string("must be ") + rule;
          return "";
        }
      },
      access);
}

void DaemonSetting::copy(const DaemonConfig& from, DaemonConfig& to) const {
  std::visit(
      [&](const auto& a) {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SettingChoice>)
          a.set(to, a.get(from));
        else
          a.ref(to) = a.ref(const_cast<DaemonConfig&>(from));  // read only
      },
      access);
}

const std::vector<DaemonSetting>& daemon_settings() {
  using C = DaemonConfig;
  static const std::vector<DaemonSetting> table = {
      // ---- inputs
      field("model", "model file written by `tandem train` (required)", [](C& c) -> auto& { return c.model; },
            "given (required)", non_empty),
      field("task", "task to run, or \"auto\": the model's task recogniser decides (a one-task model runs its task; "
                    "a model of several tasks without a recogniser is refused)",
            [](C& c) -> auto& { return c.task; }, "a task label or \"auto\"", non_empty),
      field("urdf", "URDF the targets are validated against (empty: the installed share/tandem/urdf/yumi.urdf)",
            [](C& c) -> auto& { return c.urdf; }),
      // ---- LCM
      field("lcm_url", "LCM provider URL (TTL 0: nothing leaves the host)", [](C& c) -> auto& { return c.lcm_url; },
            "a non-empty URL", non_empty),
      field("channel_pose", "channel of the human poses (in)", [](C& c) -> auto& { return c.channel_pose; },
            "a non-empty name", non_empty),
      field("channel_target", "channel of the joint targets (out)", [](C& c) -> auto& { return c.channel_target; },
            "a non-empty name", non_empty),
      field("channel_belief", "channel of the task belief (out)", [](C& c) -> auto& { return c.channel_belief; },
            "a non-empty name", non_empty),
      field("channel_status", "channel of the daemon status (out)", [](C& c) -> auto& { return c.channel_status; },
            "a non-empty name", non_empty),
      field("channel_preview", "channel of the look-ahead preview (out, with preview_points > 0)",
            [](C& c) -> auto& { return c.channel_preview; }, "a non-empty name", non_empty),
      field("commander_listen_s", "listen this long on the target channel before commanding; another tandemd's "
                                  "targets there make this one yield (docs/daemon.md) [s]",
            [](C& c) -> auto& { return c.commander_listen_s; }, "in [0, 10]",
            [](double v, const C&) { return v >= 0.0 && v <= 10.0; }),
      // ---- timing
      field("rate_hz", "control loop rate [Hz] (the EGM cycle is 4 ms)", [](C& c) -> auto& { return c.rate_hz; },
            "in (0, 5000]", [](double v, const C&) { return v > 0.0 && v <= 5000.0; }),
      choice("publish", "when in its period a target goes out: on the pose's arrival, or at the period's end",
             [](C& c) -> auto& { return c.publish; },
             std::vector<std::pair<const char*, runtime::PublishMode>>{{"pose", runtime::PublishMode::on_pose}, {"tick", runtime::PublishMode::tick}}),
      field("status_rate_hz", "rate of the status and task-belief messages [Hz]",
            [](C& c) -> auto& { return c.status_rate_hz; }, "in (0, rate_hz]",
            [](double v, const C& c) { return v > 0.0 && v <= c.rate_hz; }),
      field("max_pose_age_s", "a pose older than this on arrival is stale [s]",
            [](C& c) -> auto& { return c.max_pose_age_s; }, "> 0", [](double v, const C&) { return v > 0.0; }),
      field("max_future_s", "a pose dated further ahead than this is refused (clock skew) [s]",
            [](C& c) -> auto& { return c.max_future_s; }, ">= 0", [](double v, const C&) { return v >= 0.0; }),
      field("predict_after_s", "no pose for this long: predict only [s]",
            [](C& c) -> auto& { return c.tracking.predict_after_s; }, ">= 0",
            [](double v, const C&) { return v >= 0.0; }),
      field("lost_after_s", "no pose for this long: the human is lost, the target held [s]",
            [](C& c) -> auto& { return c.tracking.lost_after_s; }, "> predict_after_s",
            [](double v, const C& c) { return v > c.tracking.predict_after_s; }),
      field("run_for_s", "stop after this long (0: until SIGINT or SIGTERM) [s]",
            [](C& c) -> auto& { return c.run_for_s; }, ">= 0", [](double v, const C&) { return v >= 0.0; }),
      // ---- validation
      choice("policy", "a target that breaks a limit is clamped into the limits, or the last target is held",
             [](C& c) -> auto& { return c.policy; },
             std::vector<std::pair<const char*, LimitPolicy>>{{"clamp", LimitPolicy::clamp}, {"hold", LimitPolicy::hold}}),
      field("accel_limit", "acceleration limit of every joint [rad/s^2]", [](C& c) -> auto& { return c.accel_limit; },
            "> 0", [](double v, const C&) { return v > 0.0; }),
      field("limit_margin", "kept away from each position limit [rad]", [](C& c) -> auto& { return c.limit_margin; },
            "in [0, 0.5)", [](double v, const C&) { return v >= 0.0 && v < 0.5; }),
      field("workspace_min", "TCP box, lower corner in yumi_body [m] (docs/validation.md)",
            [](C& c) -> auto& { return c.workspace_min; }, "below workspace_max on every axis",
            [](const std::array<double, 3>& v, const C& c) {
              return v[0] < c.workspace_max[0] && v[1] < c.workspace_max[1] && v[2] < c.workspace_max[2];
            }),
      field("workspace_max", "TCP box, upper corner in yumi_body [m]", [](C& c) -> auto& { return c.workspace_max; }),
      field("rest", "rest position of the 14 joints (right arm, then left, chain order) [rad]: the first target, "
                    "and the joints the model does not drive",
            [](C& c) -> auto& { return c.rest; }),
      // ---- process
      field("realtime", "ask for SCHED_FIFO and mlockall (runs anyway, and says so, when refused)",
            [](C& c) -> auto& { return c.realtime; }),
      field("priority", "SCHED_FIFO priority of the loop thread (the I/O thread runs one below)",
            [](C& c) -> auto& { return c.priority; }, "in [1, 99]", [](int v, const C&) { return v >= 1 && v <= 99; }),
      field("filter_threads", "threads of a filter step: 2 gives it a real-time worker thread (identical results, "
                              "about half the step time)",
            [](C& c) -> auto& { return c.filter_threads; }, "1 or 2", [](int v, const C&) { return v == 1 || v == 2; }),
      field("spin_us", "busy-wait window of the loop thread around the next pose's expected arrival [us] (0: sleep)",
            [](C& c) -> auto& { return c.spin_us; }, "in [0, 1000]", [](int v, const C&) { return v >= 0 && v <= 1000; }),
      field("correction_decay", "command smoother: each correction reaches the targets (1 - decay) at once, the rest "
                                "over the next filter steps (0: off)",
            [](C& c) -> auto& { return c.correction_decay; }, "in [0, 1)",
            [](double v, const C&) { return v >= 0.0 && v < 1.0; }, "--smooth-corrections"),
      field("gate_false_alarm", "innovation gate: a pose whose innovation is this improbable under the filter's own "
                                "prediction is a glitch, predicted through (0: off; docs/filter.md)",
            [](C& c) -> auto& { return c.gate_false_alarm; }, "in [0, 0.5]",
            [](double v, const C&) { return v >= 0.0 && v <= 0.5; }),
      field("gate_reacquire_s", "innovation gate: no pose accepted for this long and the gate opens for a person who "
                                "really moved (0: never) [s]",
            [](C& c) -> auto& { return c.gate_reacquire_s; }, "in [0, 3600]",
            [](double v, const C&) { return v >= 0.0 && v <= 3600.0; }),
      field("gate_jump_factor", "innovation gate's jump test: a pose that moved more than this many times the "
                                "demonstrations' largest step since the previous one is a glitch, gated until it jumps "
                                "back or the gate opens (0: off; docs/filter.md)",
            [](C& c) -> auto& { return c.gate_jump_factor; }, "in [0, 1e6]",
            [](double v, const C&) { return v >= 0.0 && v <= 1e6; }),
      field("gate_phase_slip", "innovation gate's phase-slip test: a pose outside the gate whose innovation a phase "
                               "error of at most this fraction of the motion explains (a faster or slower person) is "
                               "taken, not gated (0: off; docs/filter.md)",
            [](C& c) -> auto& { return c.gate_phase_slip; }, "in [0, 1]",
            [](double v, const C&) { return v >= 0.0 && v <= 1.0; }),
      field("preview_points", "look-ahead preview: publish the targets of the next K loop periods with their sigma, "
                              "as if no pose came (joint_preview_t; 0: none)",
            [](C& c) -> auto& { return c.preview_points; }, "in [0, 250]",
            [](int v, const C&) { return v >= 0 && v <= runtime::kMaxPreviewPoints; }),
      field("preview_rate_hz", "look-ahead preview: previews per second [Hz]",
            [](C& c) -> auto& { return c.preview_rate_hz; }, "in (0, rate_hz]",
            [](double v, const C& c) { return v > 0.0 && v <= c.rate_hz; }),
  };
  return table;
}

const DaemonSetting* find_daemon_setting(const std::string& key) {
  for (const DaemonSetting& s : daemon_settings())
    if (key == s.key) return &s;
  return nullptr;
}

std::string daemon_settings_markdown() {
  const DaemonConfig defaults;
  std::string md = "| key | flag | default | valid values | meaning |\n|---|---|---|---|---|\n";
  for (const DaemonSetting& s : daemon_settings()) {
    std::string help = s.help;
    if (s.old_flag) help += std::string(" (old flag `") + s.old_flag + "` still accepted)";
    md += std::string("| `") + s.key + "` | `" + s.flag() + "` | `" + s.value_text(defaults) + "` | " + valid_values(s) +
          " | " + help + " |\n";
  }
  return md;
}

}  // namespace tandem::transport
