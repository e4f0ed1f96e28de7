/* The model part of the C API from C99: load a trained model file (argv[1]), make a filter
 * per task, step it, and reject bad files and arguments with a status and a message.
 * Exit 0 = pass. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "c_check.h"
#include "tandem/tandem.h"

#if defined(__x86_64__)
#include <xmmintrin.h>
#endif


/* Reads the hand_x, hand_y, hand_z columns of a demonstration CSV into rows (row-major n×3, at
 * most max_rows); returns the number of rows, or -1. */
static int read_hand_csv(const char* path, double* rows, int max_rows) {
  FILE* f = fopen(path, "r");
  char line[4096];
  int col[3] = {-1, -1, -1}, n = 0, c;
  if (!f) return -1;
  if (fgets(line, sizeof line, f)) {
    char* tok = strtok(line, ",\r\n");
    for (c = 0; tok; ++c, tok = strtok(NULL, ",\r\n")) {
      if (strcmp(tok, "hand_x") == 0) col[0] = c;
      if (strcmp(tok, "hand_y") == 0) col[1] = c;
      if (strcmp(tok, "hand_z") == 0) col[2] = c;
    }
  }
  while (col[0] >= 0 && col[1] >= 0 && col[2] >= 0 && n < max_rows && fgets(line, sizeof line, f)) {
    char* tok = strtok(line, ",\r\n");
    for (c = 0; tok; ++c, tok = strtok(NULL, ",\r\n")) {
      if (c == col[0]) rows[3 * n] = strtod(tok, NULL);
      if (c == col[1]) rows[3 * n + 1] = strtod(tok, NULL);
      if (c == col[2]) rows[3 * n + 2] = strtod(tok, NULL);
    }
    ++n;
  }
  fclose(f);
  return col[0] >= 0 && col[1] >= 0 && col[2] >= 0 ? n : -1;
}

/* Task recognition through the C API on a held-out-style handover_low stream (argv[2]). */
static void check_recognize(const char* model_path, const char* csv) {
  static double window[3 * 1000];
  tandem_model* model = NULL;
  int has = -1, decision = -5, d_full = -5, n, c, T = 0;
  double probs[2] = {-7.0, -7.0}, probs2[2], norm[2], progress = -1.0;
  CHECK(tandem_model_load(model_path, &model) == TANDEM_OK && model != NULL);
  if (!model) return;
  CHECK(tandem_model_dims(model, NULL, NULL, &T) == TANDEM_OK && T == 2);
  CHECK(tandem_model_has_recognizer(model, &has) == TANDEM_OK && has == 1);
  n = read_hand_csv(csv, window, 1000);
  CHECK(n > 20);
  if (n <= 20) {
    tandem_model_destroy(model);
    return;
  }
  /* The whole stream: handover_low (task 1), the window complete. */
  CHECK(tandem_model_recognize(model, window, n, probs, &decision) == TANDEM_OK);
  CHECK(decision == 1);
  d_full = decision;
  for (c = 0; c < 2; ++c) CHECK(probs[c] >= 0.0 && probs[c] <= 1.0);
  CHECK(probs[1] > 0.6 && probs[1] > probs[0]);
  CHECK(tandem_model_recognize_ex(model, window, n, probs2, norm, &progress, &decision) == TANDEM_OK);
  CHECK(probs2[0] == probs[0] && probs2[1] == probs[1] && decision == 1);
  CHECK(fabs(norm[0] + norm[1] - 1.0) < 1e-12 && fabs(norm[1] - probs[1] / (probs[0] + probs[1])) < 1e-12);
  CHECK(progress == 1.0);
  /* Only the first two samples: the window is nearly empty, so no decision yet. */
  CHECK(tandem_model_recognize_ex(model, window, 2, probs2, NULL, &progress, &decision) == TANDEM_OK);
  CHECK(decision == -1 && progress < 0.3);
  printf("c api recognize: %d samples of %s -> decision %d, eta (%.3f, %.3f), normalised (%.3f, %.3f)\n", n, csv,
         d_full, probs[0], probs[1], norm[0], norm[1]);
  /* Bad arguments: a status, a message, the outputs untouched. */
  probs2[0] = probs2[1] = -7.0;
  decision = -5;
  CHECK(tandem_model_recognize(model, window, 1, probs2, &decision) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(strstr(tandem_last_error(), "too short") != NULL);
  CHECK(probs2[0] == -7.0 && probs2[1] == -7.0 && decision == -5);
  window[3 * 4 + 1] = NAN;
  CHECK(tandem_model_recognize(model, window, n, probs2, &decision) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(strstr(tandem_last_error(), "row 4 contains NaN") != NULL);
  CHECK(probs2[0] == -7.0 && decision == -5);
  CHECK(tandem_model_recognize(model, NULL, n, probs2, &decision) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(tandem_model_recognize(model, window, n, NULL, &decision) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(tandem_model_recognize(model, window, n, probs2, NULL) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(tandem_model_recognize(NULL, window, n, probs2, &decision) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(tandem_model_has_recognizer(NULL, &has) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(decision == -5);
  tandem_model_destroy(model);
}

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s MODEL.json [HUMAN.csv]\n", argv[0]);
    return 2;
  }
  if (argc >= 3) check_recognize(argv[1], argv[2]);
  tandem_model* model = NULL;
  CHECK(tandem_model_load(argv[1], &model) == TANDEM_OK);
  if (!model) {
    fprintf(stderr, "load failed: %s\n", tandem_last_error());
    return 1;
  }
  int D = 0, F = 0, T = 0;
  CHECK(tandem_model_dims(model, &D, &F, &T) == TANDEM_OK);
  /* 7 joints, phase, phase rate, 8 demonstrations per task -> one style coordinate (--style
   * auto, docs/model.md); hand xyz; two tasks */
  CHECK(D == 10 && F == 3 && T == 2);
  if (D > 16) return 1;
  CHECK(strcmp(tandem_model_task_label(model, 1), "handover_low") == 0);
  CHECK(tandem_model_task_label(model, 2) == NULL);

  tandem_filter* flt = NULL;
  CHECK(tandem_model_filter(model, "handover_low", &flt) == TANDEM_OK && flt != NULL);
  tandem_model_destroy(model); /* the filter keeps what it needs */
  double pi[3] = {0.95, -0.3, 0.1}, Sp[9] = {0}, m[16], P[256];
  int k;
#if defined(__x86_64__)
  const unsigned csr = _mm_getcsr();
#endif
  for (k = 0; k < 5 && flt; ++k) {
    int st = tandem_filter_step(flt, pi, Sp, m, P);
    CHECK(st == TANDEM_OK || st == TANDEM_GATED);
    pi[0] -= 0.02;
  }
#if defined(__x86_64__)
  CHECK(_mm_getcsr() == csr); /* the caller's floating-point control state, as it was */
#endif
  for (k = 0; k < D; ++k) CHECK(isfinite(m[k]) && P[k * (D + 1)] > 0.0);
  /* The innovation gate: a pose 1 km off is gated, the outputs hold the prediction, and it is
   * counted; with the gate off the same pose is an update. */
  long gated = -1, reacq = -1, gated0 = -1;
  CHECK(tandem_filter_gate_counts(flt, &gated0, NULL) == TANDEM_OK && gated0 >= 0);
  double glitch[3] = {1000.95, -0.3, 0.1}, mg[16], Pg[256];
  CHECK(tandem_filter_step(flt, glitch, Sp, mg, Pg) == TANDEM_GATED);
  for (k = 0; k < D; ++k) CHECK(isfinite(mg[k]) && Pg[k * (D + 1)] > 0.0);
  CHECK(tandem_filter_gate_counts(flt, &gated, &reacq) == TANDEM_OK && gated == gated0 + 1 && reacq == 0);
  CHECK(tandem_filter_set_gate(flt, 0.7, 6) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(strstr(tandem_last_error(), "false-alarm rate") != NULL);
  CHECK(tandem_filter_set_gate(flt, 0.0, 0) == TANDEM_OK);
  CHECK(tandem_filter_step(flt, glitch, Sp, mg, Pg) != TANDEM_GATED);
  CHECK(tandem_filter_gate_counts(flt, &gated, NULL) == TANDEM_OK && gated == gated0 + 1);
  CHECK(tandem_filter_set_gate(NULL, 0.0, 0) == TANDEM_E_INVALID_ARGUMENT);
  tandem_filter_destroy(flt);

  /* Bad files and arguments: a status, a message, *out set to NULL. */
  tandem_model* bad = (tandem_model*)1;
  CHECK(tandem_model_load("/nonexistent/model.json", &bad) == TANDEM_E_IO && bad == NULL);
  CHECK(strstr(tandem_last_error(), "cannot open") != NULL);
  CHECK(tandem_model_load(NULL, &bad) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(tandem_model_load(argv[1], &model) == TANDEM_OK);
  tandem_filter* f2 = (tandem_filter*)1;
  CHECK(tandem_model_filter(model, "juggling", &f2) == TANDEM_E_INVALID_ARGUMENT && f2 == NULL);
  CHECK(strstr(tandem_last_error(), "no task 'juggling'") != NULL);
  CHECK(tandem_model_filter(NULL, NULL, &f2) == TANDEM_E_INVALID_ARGUMENT);
  tandem_model_destroy(model);
  tandem_model_destroy(NULL);
  if (failures == 0) printf("c api model: all checks passed\n");
  return failures == 0 ? 0 : 1;
}
