/* The C API from C99: a GP built from C arrays predicts what the dense formula gives, and bad
 * arguments give status codes with a message and change nothing. Exit 0 = pass. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "c_check.h"
#include "tandem/tandem.h"


int main(void) {
  /* One input dimension, two points, one output: closed form available. */
  const double X[2] = {0.0, 1.0}, Y[2] = {1.0, -1.0};
  const double log_ell[1] = {0.0}, log_sf[1] = {0.0}, log_sn[1] = {log(0.1)};
  tandem_gp* gp = NULL;
  CHECK(tandem_gp_create(2, 1, 1, X, Y, NULL, log_ell, log_sf, log_sn, &gp) == TANDEM_OK);
  CHECK(gp != NULL);
  int n = 0, d = 0, e = 0;
  CHECK(tandem_gp_dims(gp, &n, &d, &e) == TANDEM_OK && n == 2 && d == 1 && e == 1);

  /* K̃ = [[1.01, k], [k, 1.01]], k = exp(-1/2); at x = 0.5 both kernel values are exp(-1/8). */
  const double k = exp(-0.5), a = 1.01, ks = exp(-0.125);
  const double det = a * a - k * k;
  const double beta0 = (a * Y[0] - k * Y[1]) / det, beta1 = (a * Y[1] - k * Y[0]) / det;
  const double quad = ks * ks * (2 * a - 2 * k) / det;
  double x = 0.5, m = 0, v = 0;
  CHECK(tandem_gp_predict(gp, &x, &m, &v) == TANDEM_OK);
  CHECK(fabs(m - ks * (beta0 + beta1)) < 1e-12);
  CHECK(fabs(v - (1.0 - quad)) < 1e-12);

  /* Moments at a Gaussian input: Σ = 0 is the deterministic prediction plus the noise
   * (math-spec §5 "Limit Σ = 0"); a wide Σ shrinks the mean towards the prior. */
  double mu = 0.5, Sig0 = 0.0, M = 0, V = 0, C = 1;
  CHECK(tandem_gp_moments(gp, &mu, &Sig0, 1, &M, &V, &C) == TANDEM_OK);
  CHECK(fabs(M - m) < 1e-12);
  CHECK(fabs(V - (v + 0.01)) < 1e-12);
  CHECK(fabs(C) < 1e-15);
  double Sig_wide = 100.0, Mw = 0, Vw = 0, Cw = 0;
  CHECK(tandem_gp_moments(gp, &mu, &Sig_wide, 0, &Mw, &Vw, &Cw) == TANDEM_OK);
  CHECK(fabs(Mw) < fabs(m) && Vw > 0.0);
  double Sig_bad = -1.0, Mb = 7.0, Vb = 7.0, Cb = 7.0;
  CHECK(tandem_gp_moments(gp, &mu, &Sig_bad, 1, &Mb, &Vb, &Cb) == TANDEM_E_NUMERICAL);
  CHECK(Mb == 7.0 && Vb == 7.0 && Cb == 7.0);

  /* Bad arguments: a status, a message, outputs untouched. */
  double nan_x = NAN, m2 = 42.0, v2 = 42.0;
  CHECK(tandem_gp_predict(gp, &nan_x, &m2, &v2) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(m2 == 42.0 && v2 == 42.0);
  CHECK(strstr(tandem_last_error(), "NaN") != NULL);
  CHECK(tandem_gp_predict(NULL, &x, &m2, &v2) == TANDEM_E_INVALID_ARGUMENT);
  tandem_gp* bad = (tandem_gp*)1;
  CHECK(tandem_gp_create(0, 1, 1, X, Y, NULL, log_ell, log_sf, log_sn, &bad) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(bad == NULL);
  const double Ynan[2] = {1.0, NAN};
  CHECK(tandem_gp_create(2, 1, 1, X, Ynan, NULL, log_ell, log_sf, log_sn, &bad) == TANDEM_E_INVALID_ARGUMENT);
  CHECK(strlen(tandem_last_error()) > 0);
  CHECK(tandem_gp_predict(gp, &x, &m, &v) == TANDEM_OK && tandem_last_error()[0] == '\0');

  tandem_gp_destroy(gp);
  tandem_gp_destroy(NULL);
  if (failures == 0) printf("c api: all checks passed\n");
  return failures == 0 ? 0 : 1;
}
