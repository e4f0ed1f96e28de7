/* The model part of the C API from C99: load a trained model file (argv[1]), make a filter
 * per task, step it, and reject bad files and arguments with a status and a message.
 * Exit 0 = pass. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "c_check.h"
#include "tandem/tandem.h"


int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s MODEL.json\n", argv[0]);
    return 2;
  }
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
  for (k = 0; k < 5 && flt; ++k) {
    CHECK(tandem_filter_step(flt, pi, Sp, m, P) == TANDEM_OK);
    pi[0] -= 0.02;
  }
  for (k = 0; k < D; ++k) CHECK(isfinite(m[k]) && P[k * (D + 1)] > 0.0);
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
