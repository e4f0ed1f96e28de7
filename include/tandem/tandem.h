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
  TANDEM_GATED = 1,               /**< tandem_filter_step: the observation was gated as a glitch */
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

#ifdef __cplusplus
}
#endif
#endif /* TANDEM_TANDEM_H */
