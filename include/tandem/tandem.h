/**
 * @file
 * tandem's C API: opaque handles, integer status codes and a last-error string.
 *
 * Conventions
 * - Every function returns TANDEM_OK (0) or a negative TANDEM_E_* code; on failure nothing
 *   the caller passed is changed, and tandem_last_error() says why. The one positive code,
 *   TANDEM_GATED, is a success of tandem_filter_step that took no update (see there).
 * - The caller's floating-point control state is left as it was found (the filter flushes
 *   subnormal numbers to zero inside each call only, docs/filter.md "Bounded step time").
 * - No C++ exception crosses this interface: every entry point catches everything.
 * - Matrices are dense, row-major, double precision; the caller owns every buffer and gives
 *   its dimensions as documented ("n×d" = n rows of d values).
 * - Handles are not thread-safe: use one handle per thread (the error string is per thread).
 * - The header compiles as C99 and as C++.
 */
#ifndef TANDEM_TANDEM_H
#define TANDEM_TANDEM_H

#ifdef __cplusplus
extern "C" {
#endif

/** Status codes. */
enum tandem_status {
  TANDEM_OK = 0,
  TANDEM_GATED = 1,               /**< a step whose observation was gated as a glitch (no update) */
  TANDEM_STALE = 2,               /**< tandem_tracker_observe: that step can no longer be observed;
                                       nothing changed */
  TANDEM_E_INVALID_ARGUMENT = -1, /**< a NULL pointer, a bad dimension, NaN/Inf, … */
  TANDEM_E_NUMERICAL = -2,        /**< a matrix that should be positive definite is not */
  TANDEM_E_IO = -3,               /**< a file cannot be read or is malformed */
  TANDEM_E_INTERNAL = -4          /**< an unexpected failure (out of memory, a bug) */
};

/** The message of the last failed call on this thread ("" if none). Valid until the next
 *  call on the same thread. */
const char* tandem_last_error(void);

/** The library version, "MAJOR.MINOR.PATCH". */
const char* tandem_version(void);

/** The version of this interface (functions, structs, codes). It grows when anything of it
 *  changes; a caller checks `tandem_abi_version() == TANDEM_ABI_VERSION` (the header it was
 *  compiled with) before using the library it loaded. */
#define TANDEM_ABI_VERSION 5
int tandem_abi_version(void);

/** A multi-output GP regression model (math-spec §3) with its moment-matching workspace. */
typedef struct tandem_gp tandem_gp;

/**
 * Builds a GP with E independent outputs over N training points of dimension D.
 * @param n, d, e  N ≥ 1, D ≥ 1, E ≥ 1
 * @param X        training inputs, n×d
 * @param Y        training targets, n×e
 * @param mean     constant prior mean per output (length e), or NULL for zero
 * @param log_ell  log length-scales, e×d
 * @param log_sf   log signal standard deviations, length e
 * @param log_sn   log noise standard deviations, length e
 * @param out      receives the handle (set to NULL on failure)
 * Cost O(e·n³). TANDEM_E_NUMERICAL when a Gram matrix stays indefinite after jitter.
 */
int tandem_gp_create(int n, int d, int e, const double* X, const double* Y, const double* mean,
                     const double* log_ell, const double* log_sf, const double* log_sn,
                     tandem_gp** out);

/** Frees a GP; NULL is allowed. */
void tandem_gp_destroy(tandem_gp* gp);

/** Dimensions of a GP (any output pointer may be NULL). */
int tandem_gp_dims(const tandem_gp* gp, int* n, int* d, int* e);

/**
 * (G1)–(G2) at a deterministic input.
 * @param x         input, length d
 * @param mean_out  posterior mean, length e
 * @param var_out   latent posterior variance (without noise), length e
 */
int tandem_gp_predict(const tandem_gp* gp, const double* x, double* mean_out, double* var_out);

/**
 * Exact moments (math-spec (MM1)–(MM6)) of the GP's outputs at a Gaussian input
 * x ~ N(mu, Sigma). Allocates nothing (the handle owns the workspace).
 * @param mu          input mean, length d
 * @param Sigma       input covariance, d×d, symmetric positive semi-definite
 * @param with_noise  non-zero: add each output's noise variance to V's diagonal (filtering)
 * @param M           predicted mean, length e
 * @param V           predicted covariance, e×e
 * @param C           input–output covariance Cov[x, g(x)], d×e (not Σ⁻¹C)
 * TANDEM_E_INVALID_ARGUMENT on NaN/Inf; TANDEM_E_NUMERICAL when Sigma is not PSD.
 */
int tandem_gp_moments(tandem_gp* gp, const double* mu, const double* Sigma, int with_noise,
                      double* M, double* V, double* C);

/** A GP-ADF filter (math-spec §6): dynamics GP f (state D → D) and measurement GP h
 *  (state D → observation F), with its belief and workspace. */
typedef struct tandem_filter tandem_filter;

/**
 * Builds a filter from copies of two GPs: f with d = e = D, h with d = D and e = F.
 * @param delta_targets non-zero: f predicts the increment ξ_k − ξ_{k−1} (P2); zero: the
 *                      next state itself (P1)
 * The belief starts at m = 0, P = I; set it with tandem_filter_reset().
 */
int tandem_filter_create(const tandem_gp* f, const tandem_gp* h, int delta_targets,
                         tandem_filter** out);

/** Conventions of f's outputs for tandem_filter_create_ex (math-spec §6, (P1)/(P2)). */
enum tandem_target {
  TANDEM_TARGET_DELTA = 0,    /**< output i predicts the increment ξ_i,k − ξ_i,k−1 (P2) */
  TANDEM_TARGET_ABSOLUTE = 1, /**< output i predicts ξ_i,k itself (P1) */
  TANDEM_TARGET_ADVANCE = 2   /**< output i predicts ξ_i,k − ξ_i,k−1 − ξ_i+1,k−1: component i + 1
                                   is the rate of component i (a phase advancing by its rate);
                                   not for the last component */
};

/**
 * tandem_filter_create with one convention per output of f (the mixed targets of the models
 * `tandem train` writes): targets has D entries of enum tandem_target.
 * @param advanced_inputs non-zero: f is evaluated at the advanced state (docs/filter.md); needs
 *                        at least one TANDEM_TARGET_ADVANCE output
 */
int tandem_filter_create_ex(const tandem_gp* f, const tandem_gp* h, const int* targets,
                            int advanced_inputs, tandem_filter** out);

/** Sets the belief: m0 (length D), P0 (D×D, symmetric positive semi-definite). */
int tandem_filter_reset(tandem_filter* flt, const double* m0, const double* P0);

/**
 * One predict + update step (P1/P2, U1–U5) on the observation pi (length F) with its own
 * covariance Sigma_pi (F×F, PSD). Writes the new belief to m_out (D) and P_out (D×D).
 * Allocates nothing. On TANDEM_E_NUMERICAL (innovation or posterior not positive definite)
 * the belief is kept and the outputs are untouched. TANDEM_GATED: the observation failed the
 * innovation gate (below); the belief moved to the prediction, written to the outputs.
 */
int tandem_filter_step(tandem_filter* flt, const double* pi, const double* Sigma_pi,
                       double* m_out, double* P_out);

/*
 * The innovation gate of tandem_filter_step (docs/filter.md "Innovation gate"): an observation
 * whose normalised innovation squared under the filter's own prediction exceeds the chi-square
 * quantile of `false_alarm` is gated: the step returns TANDEM_GATED and writes the *prediction*
 * (as for a dropout) to m_out and P_out. After `reacquire_steps` steps without an accepted
 * observation the gate opens until an observation passes it again (re-acquisition). A filter
 * starts with the gate on: false_alarm 1e-4 and 6 steps for tandem_filter_create, and the
 * model's step period converted from 0.3 s for tandem_model_filter (what tandemd runs).
 */

/** Sets the gate: false_alarm in [0, 0.5] (0: off), reacquire_steps >= 0 (0: never). */
int tandem_filter_set_gate(tandem_filter* flt, double false_alarm, long reacquire_steps);

/** Counts since the filter was made: observations gated, re-acquisitions (either may be NULL). */
int tandem_filter_gate_counts(const tandem_filter* flt, long* gated, long* reacquisitions);

/** Frees a filter; NULL is allowed. */
void tandem_filter_destroy(tandem_filter* flt);

/** A trained model file (tandem train): one or more tasks, each a GP-ADF filter model with its
 *  initial belief. Immutable; filters made from it stay valid after it is destroyed. */
typedef struct tandem_model tandem_model;

/**
 * Loads and checks a model file (docs/model.md). TANDEM_E_IO with the reason (e.g. "tasks[0].f.X:
 * contains NaN or Inf") when the file is missing, damaged or of another schema version.
 */
int tandem_model_load(const char* path, tandem_model** out);

/** Dimensions: state D, observation F, number of tasks (any pointer may be NULL). */
int tandem_model_dims(const tandem_model* model, int* state_dim, int* obs_dim, int* tasks);

/** The label of task i (0 ≤ i < tasks), valid while the model lives; NULL when out of range. */
const char* tandem_model_task_label(const tandem_model* model, int i);

/** The number of robot joints J the model drives (the leading J state components are their
 *  positions) and the filter's step period [s] (either pointer may be NULL). */
int tandem_model_joints(const tandem_model* model, int* joints, double* period_s);

/** Names, valid while the model lives; NULL (and a last error) when i is out of range:
 *  state component i (0 ≤ i < state_dim: the joint names, "<joint>/velocity", "phase",
 *  "phase_rate", "style_1", …), observation i (0 ≤ i < obs_dim, the human DoFs) and driven
 *  joint i (0 ≤ i < joints, URDF joint names). */
const char* tandem_model_state_name(const tandem_model* model, int i);
const char* tandem_model_obs_name(const tandem_model* model, int i);
const char* tandem_model_joint_name(const tandem_model* model, int i);

/**
 * A filter for one task (task = its label, or NULL for the first task), with its belief set to
 * the task's initial belief (m_0, P_0). Free it with tandem_filter_destroy().
 */
int tandem_model_filter(const tandem_model* model, const char* task, tandem_filter** out);

/** Frees a model; NULL is allowed. */
void tandem_model_destroy(tandem_model* model);

/** *has = 1 when the model carries a task recognizer (trained by `tandem train` for two or more
 *  tasks), 0 when not (a one-task model, or one trained with --no-recognizer). */
int tandem_model_has_recognizer(const tandem_model* model, int* has);

/**
 * Task recognition (docs/recognition.md) from the beginning of one person's motion.
 * @param window     n human observations, row-major n×F (F = obs_dim of tandem_model_dims, the
 *                   model's human DoFs in order, in its human unit), oldest first, from where the
 *                   person starts: the recognizer's window is the start of the stream (a path
 *                   length, so the sampling rate and the person's speed do not matter); samples
 *                   after the window is full change nothing.
 * @param n          number of observations, 2 ≤ n ≤ 10⁷
 * @param probs_out  length tasks (tandem_model_dims): η_c, the probability of task c from task c's
 *                   own one-vs-rest classifier, in the model's task order. Independent
 *                   classifiers: they do NOT sum to 1. The decision uses these.
 * @param decision   receives the decided task index (0 ≤ d < tasks) or -1 = unknown: the
 *                   observations are fed one by one through the online rule (threshold on η,
 *                   hysteresis, minimum window fill) and this is its decision after the last one.
 * TANDEM_E_INVALID_ARGUMENT for a NULL pointer, n out of range, NaN/Inf in the window, or a model
 * without a recognizer; the outputs are then untouched. Allocates: not for a real-time loop.
 * Cost O(n·F + C·(M·F·N + N²)) for C tasks, N training streams, M window points.
 */
int tandem_model_recognize(const tandem_model* model, const double* window, int n,
                           double* probs_out, int* decision);

/**
 * tandem_model_recognize with two more outputs, each optional (NULL = not wanted):
 * @param normalised_out  length tasks: η_c / Σ_c' η_c', a heuristic distribution over the known
 *                        tasks (sums to 1, has no "unknown" mass): for display, never for deciding.
 * @param progress_out    how full the recognizer's window is, in [0, 1] (1 = complete).
 */
int tandem_model_recognize_ex(const tandem_model* model, const double* window, int n,
                              double* probs_out, double* normalised_out, double* progress_out,
                              int* decision);

/** The decision tandemd (`--task auto`) and `tandem recognize` take on the same samples: the
 *  classifiers' (tandem_model_recognize) *with the novelty test* (docs/recognition.md
 *  "Novelty"): each task's own filter runs over the window, and a task is decided only when its
 *  filter explains the motion and no other task's explains it better; "unknown" (-1) otherwise,
 *  also for a motion of no task that the classifiers assign. `window`: as for
 *  tandem_model_recognize, the samples `period_s` seconds apart (a finite value in (0, 60]).
 *  `*decision` is the outcome after the last sample (a decision taken stays, as in the daemon);
 *  `novelty_out` (may be NULL): per task, the filter's moving average of NIS / scale there
 *  (≤ the threshold: it explains the motion). Allocates (a window function). Errors as
 *  tandem_model_recognize, and a bad period. ABI 5. */
int tandem_model_recognize_novelty(const tandem_model* model, const double* window, int n, double period_s,
                                   int* decision, double* novelty_out);


/* ---------------------------------------------------------------------------------------------
 * The tracker: tandemd's filter for one task of a model file, on the model's clock.
 *
 * The same filter::Tracker the daemon, `tandem predict` and the evaluation run, with the daemon's
 * innovation gate (the task's calibrated threshold, re-acquisition after 0.3 s without an
 * accepted observation, on the caller's clock) and its start: the first observation after
 * creation or tandem_tracker_restart() starts the belief at the task's initial belief N(m_0, P_0)
 * at step 0, time t_0 = its t, without an update (row 0 of `tandem predict`). From there, time t
 * [s, any monotonic clock, the same for every call] is step k = round((t − t_0) / period).
 * Observations one model period apart give the daemon's targets bit for bit
 * (test/c_api/test_c_api_tracker.cpp): its per-pose clock steps once per pose, and so does
 * tandem_tracker_update().
 *
 * Each call below but _create and _destroy allocates nothing when it succeeds (a failing one may:
 * it writes the last-error message); a step's cost does not depend on the data (docs/filter.md "Bounded step
 * time"), and a call that crosses a gap of g steps without observation costs g
 * predictions through f. So that no time (a clock that jumped, a person lost for minutes) can
 * make one call run for long, a time more than TANDEM_MAX_GAP_STEPS steps after the belief's is
 * an invalid argument (nothing changes): restart the tracker for a person seen again after that
 * long. A time more than half a period before t_0 is an invalid argument too. On failure the
 * belief is kept and no output is written.
 * ------------------------------------------------------------------------------------------ */
typedef struct tandem_tracker tandem_tracker;

/** The most steps tandem_tracker_preview() looks ahead (its buffers are sized at creation). */
#define TANDEM_PREVIEW_MAX 256

/** The longest gap, in steps after the belief's, that tandem_tracker_observe, _predict and
 *  _command predict across (12.8 s at the 50 ms step of the shipped models). */
#define TANDEM_MAX_GAP_STEPS 256

/** What one step did (tandem_tracker_observe, _update, _predict). */
typedef struct tandem_step_info {
  int status;             /**< the call's return code */
  int code;               /**< the filter's step code: 0 ok, 1 non-finite observation, 2 predict
                               failed, 3 update failed, 4 innovation not PD, 5 posterior not PD,
                               6 stale step, 7 gated (docs/filter.md) */
  long step;              /**< the belief's step after the call */
  int predicted;          /**< 1: the belief at `step` is a prediction (no observation taken) */
  int started;            /**< 1: this observation started the belief (the first one) */
  int out_of_support;     /**< 1: f or h was out of its training support at the belief */
  double log_likelihood;  /**< log N(π | m_h, S + Σ_π); NaN when not computed */
  double nis;             /**< normalised innovation squared (what the gate tests); NaN if none */
  double gate_threshold;  /**< the gate's threshold for this observation (+Inf: gate off) */
  double inflation;       /**< ≥ 1: S was inflated for a re-acquisition; 1: the plain update */
  double jitter;          /**< absolute jitter added to S's diagonal (0: none) */
} tandem_step_info;

/** Counts since the tracker was made. */
typedef struct tandem_tracker_counts {
  long updates;         /**< observations taken (filter updates) */
  long predictions;     /**< predict-only steps: tandem_tracker_predict, the gaps before an
                             observation, and tandem_tracker_command's look-ahead */
  long gated;           /**< observations the innovation gate turned away */
  long reacquisitions;  /**< times the gate opened for a person who really moved */
  long stale;           /**< observations of a step already passed (nothing changed) */
  long failures;        /**< steps that failed numerically (belief kept) */
} tandem_tracker_counts;

/** A tracker for one task of the model (task = its label, or NULL for the first task). It keeps
 *  what it needs of the model: the model may be destroyed before it. */
int tandem_tracker_create(const tandem_model* model, const char* task, tandem_tracker** out);

/** Frees a tracker; NULL is allowed. */
void tandem_tracker_destroy(tandem_tracker* tr);

/** Dimensions (any pointer may be NULL): state D, observation F, driven joints J, period [s]. */
int tandem_tracker_dims(const tandem_tracker* tr, int* state_dim, int* obs_dim, int* joints,
                        double* period_s);

/** The task's label, valid while the tracker lives. */
const char* tandem_tracker_task(const tandem_tracker* tr);

/** Forgets the person: the next observation starts the belief again (at the task's N(m_0, P_0),
 *  t_0 = its time). The counts are kept. */
int tandem_tracker_restart(tandem_tracker* tr);

/**
 * The observation pi (length F, the model's human DoFs in its human unit) with its own
 * covariance Sigma_pi (F×F, symmetric PSD) at time t: the observation of step
 * k = round((t − t_0)/period). A step after the belief's is predicted to (the steps in between
 * without observation) and updated; the belief's own step is updated if it is still a
 * prediction (tandem_tracker_command looked ahead to it); an earlier one changes nothing
 * (TANDEM_STALE). TANDEM_GATED: the gate turned it away, the belief is that step's prediction.
 * @param info  optional (NULL): what the step did
 * TANDEM_E_INVALID_ARGUMENT on NULL, NaN/Inf or a non-PSD Sigma_pi, t before t_0 or out of
 * range; TANDEM_E_NUMERICAL when the step failed (belief kept). info is written in every case
 * but an invalid argument.
 */
int tandem_tracker_observe(tandem_tracker* tr, double t, const double* pi, const double* Sigma_pi,
                           tandem_step_info* info);

/** Predict only (a dropout) up to the step of time t (nothing when that step is not after the
 *  belief's); needs a started belief. */
int tandem_tracker_predict(tandem_tracker* tr, double t, tandem_step_info* info);

/**
 * The predict/update split, as tandemd runs it. tandem_tracker_prepare() computes the one-step
 * prediction of the current belief (through f) if not yet done, off the pose → target path;
 * tandem_tracker_update() takes the observation of the next step (the belief's step + 1,
 * whatever the time) and costs only the update through h when prepared. prepare then update is
 * the same step, bit for bit, as update alone. update on a tracker not started yet starts it
 * (as tandem_tracker_observe at t = 0).
 */
int tandem_tracker_prepare(tandem_tracker* tr);
int tandem_tracker_update(tandem_tracker* tr, const double* pi, const double* Sigma_pi,
                          tandem_step_info* info);

/**
 * The driven joints' command at time t (mean and sd, length J each, the model's robot unit):
 * the belief is predicted to step k = floor((t − t_0)/period) if that is ahead of it (it then
 * is a prediction, which an observation of step k still updates), and the mean is the
 * daemon's first-order hold m_k + α (m̂_k+1|k − m_k), α = (t − t_0)/period − k ∈ [0, 1); sd is
 * the belief's √P_ii at step k. At the time of a step (α = 0) the mean is the belief's own,
 * what tandemd publishes right after the pose. Times before the belief's step give its mean.
 */
int tandem_tracker_command(tandem_tracker* tr, double t, double* mean, double* sd);

/** Look-ahead: the driven joints' mean and sd at the next k steps (1 ≤ k ≤ TANDEM_PREVIEW_MAX),
 *  row j = step + 1 + j, row-major k×J each, from the current belief without changing it
 *  (predictions without observation: the phase's uncertainty grows, and with it, as a rule,
 *  the joints'). Cost: k predictions through f. */
int tandem_tracker_preview(tandem_tracker* tr, int k, double* mean, double* sd);

/** The belief (any pointer may be NULL): its step, its time t_0 + step·period, whether it is a
 *  prediction, its mean m (length D) and covariance P (D×D). TANDEM_E_INVALID_ARGUMENT before the
 *  first observation. */
int tandem_tracker_belief(const tandem_tracker* tr, long* step, double* t, int* predicted,
                          double* m, double* P);

/** The rate modes (docs/filter.md "Rate modes": a model trained with `--rate-modes`): their
 *  number M in *count (1: the single filter) and, when p is not NULL, the probabilities of the
 *  current belief's modes in p[0 … min(M, capacity) − 1] (they sum to 1). ABI 3. */
int tandem_tracker_modes(const tandem_tracker* tr, int* count, double* p, int capacity);

/** The gate: false_alarm in [0, 0.5] (0: off), reacquire_s in [0, 3600] (0: never re-acquire).
 *  Its jump test (docs/filter.md "Jump test", on when the model file has a step limit) keeps
 *  tandemd's default factor 5, and its phase-slip test (docs/filter.md "Phase slip": a faster or
 *  slower person is followed, not gated) tandemd's default shift 0.5; false_alarm 0 turns all
 *  of them off. */
int tandem_tracker_set_gate(tandem_tracker* tr, double false_alarm, double reacquire_s);

/** Counts since creation. */
int tandem_tracker_counts_get(const tandem_tracker* tr, tandem_tracker_counts* out);

/** The innovation gate's two tests since creation (docs/filter.md "Jump test", "Phase slip"):
 *  in *jumps the observations of counts.gated that the jump test turned away, in *slips the
 *  observations above the gate taken as phase slips (a person ahead of or behind the filter's
 *  phase; counted in counts.updates, not in counts.gated). Either pointer may be NULL. ABI 4. */
int tandem_tracker_gate_counts(const tandem_tracker* tr, long* jumps, long* slips);

/* ---------------------------------------------------------------------------------------------
 * The online task recognizer (docs/recognition.md): one person's stream, one observation at a
 * time, as tandemd decides which task's tracker to run.
 * ------------------------------------------------------------------------------------------ */
typedef struct tandem_recognizer tandem_recognizer;

/** A recognizer of the model's tasks; TANDEM_E_INVALID_ARGUMENT when the model has none
 *  (tandem_model_has_recognizer). It keeps what it needs of the model. */
int tandem_recognizer_create(const tandem_model* model, tandem_recognizer** out);

/** Frees a recognizer; NULL is allowed. */
void tandem_recognizer_destroy(tandem_recognizer* rec);

/** Starts a new stream: no samples, probabilities 0.5, decision unknown. */
int tandem_recognizer_reset(tandem_recognizer* rec);

/**
 * Adds one observation pi (length F) to the stream. Outputs, each optional (NULL): probs_out
 * (length tasks: η_c of task c's one-vs-rest classifier, not summing to 1), progress_out (the
 * window's fill in [0, 1]) and decision (task index, or -1 = unknown). Allocates nothing.
 * Fed a whole stream, it ends where tandem_model_recognize() does, bit for bit.
 */
int tandem_recognizer_observe(tandem_recognizer* rec, const double* pi, double* probs_out,
                              double* progress_out, int* decision);

#ifdef __cplusplus
}
#endif
#endif /* TANDEM_TANDEM_H */
