/* follow_human: a robot controller's use of tandem's C API (include/tandem/tandem.h), in C99.
 *
 *   follow_human MODEL.json HUMAN.csv [TASK [OBS_SD]]
 *
 * Loads a model file (`tandem train`), makes the tracker tandemd runs for one task (the first
 * when TASK is omitted or "-"), and feeds it the human of a demonstration CSV (the model's
 * human DoF columns, one row per model period, as `tandem predict` reads a CSV without
 * --time-column), each pose with the covariance OBS_SD² I (default 0). After each pose it asks
 * for the joint command at that time, which is what tandemd publishes right after the pose, and
 * writes it to stdout as CSV: time, then each driven joint's mean and sd (17 significant
 * digits, every double exactly). At the end it previews the next 10 steps (what the robot would
 * do if the person stopped being seen) and reports the tracker's counts on stderr.
 *
 * The test command runs it and compares its output with `tandem predict --digits 17` on the
 * same file, bit for bit (test/c_api/compare_follow.py): the C API runs the daemon's code.
 * Build: cc -std=c99 follow_human.c -ltandem -lm (test/CMakeLists.txt does it). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tandem/tandem.h"

#define MAX_DIM 64
#define MAX_COLUMNS 256

static int die(const char* what) {
  fprintf(stderr, "follow_human: %s: %s\n", what, tandem_last_error());
  return 1;
}

/* The column index of each of the model's F human DoFs in the CSV header `line`, or -1. */
static int find_columns(char* line, const tandem_model* model, int F, int* col) {
  char* names[MAX_COLUMNS];
  int n = 0, i, c;
  for (char* tok = strtok(line, ",\r\n"); tok && n < MAX_COLUMNS; tok = strtok(NULL, ",\r\n")) names[n++] = tok;
  for (i = 0; i < F; ++i) {
    const char* want = tandem_model_obs_name(model, i);
    col[i] = -1;
    for (c = 0; c < n; ++c)
      if (want && strcmp(names[c], want) == 0) col[i] = c;
    if (col[i] < 0) {
      fprintf(stderr, "follow_human: the CSV has no column '%s'\n", want ? want : "?");
      return -1;
    }
  }
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s MODEL.json HUMAN.csv [TASK [OBS_SD]]\n", argv[0]);
    return 2;
  }
  if (tandem_abi_version() != TANDEM_ABI_VERSION) {
    fprintf(stderr, "follow_human: libtandem's ABI is %d, this program was built for %d\n", tandem_abi_version(),
            TANDEM_ABI_VERSION);
    return 1;
  }
  const char* task = argc > 3 && strcmp(argv[3], "-") != 0 ? argv[3] : NULL;
  const double obs_sd = argc > 4 ? strtod(argv[4], NULL) : 0.0;

  tandem_model* model = NULL;
  if (tandem_model_load(argv[1], &model) != TANDEM_OK) return die("loading the model");
  int D = 0, F = 0, J = 0;
  double period = 0.0;
  tandem_model_dims(model, &D, &F, NULL);
  tandem_model_joints(model, &J, &period);
  if (F > MAX_DIM || J > MAX_DIM) {
    fprintf(stderr, "follow_human: more than %d DoFs\n", MAX_DIM);
    tandem_model_destroy(model);
    return 1;
  }
  tandem_tracker* tr = NULL;
  if (tandem_tracker_create(model, task, &tr) != TANDEM_OK) {
    tandem_model_destroy(model);
    return die("making the tracker");
  }

  FILE* in = fopen(argv[2], "r");
  char line[8192];
  int col[MAX_DIM];
  if (!in || !fgets(line, sizeof line, in) || find_columns(line, model, F, col) != 0) {
    if (in) fclose(in);
    else fprintf(stderr, "follow_human: cannot read '%s'\n", argv[2]);
    tandem_tracker_destroy(tr);
    tandem_model_destroy(model);
    return 1;
  }
  /* The header: time, then each joint's mean and sd, named as in the model. */
  printf("time_s");
  for (int j = 0; j < J; ++j) printf(",%s_mean,%s_sd", tandem_model_joint_name(model, j), tandem_model_joint_name(model, j));
  printf("\n");
  tandem_model_destroy(model); /* the tracker keeps what it needs */

  double pi[MAX_DIM], Sigma[MAX_DIM * MAX_DIM], mean[MAX_DIM], sd[MAX_DIM];
  memset(Sigma, 0, sizeof Sigma);
  for (int i = 0; i < F; ++i) Sigma[i * F + i] = obs_sd * obs_sd;
  int rows = 0, status = 0;
  while (fgets(line, sizeof line, in)) {
    int c = 0;
    for (char* tok = strtok(line, ",\r\n"); tok; tok = strtok(NULL, ",\r\n"), ++c)
      for (int i = 0; i < F; ++i)
        if (c == col[i]) pi[i] = strtod(tok, NULL);
    const double t = rows * period;
    tandem_step_info info;
    const int st = tandem_tracker_observe(tr, t, pi, Sigma, &info);
    if (st < 0) { /* a numerical failure keeps the belief: the command below is still valid */
      fprintf(stderr, "follow_human: row %d: %s\n", rows, tandem_last_error());
      if (st != TANDEM_E_NUMERICAL) {
        status = 1;
        break;
      }
    }
    if (tandem_tracker_command(tr, t, mean, sd) != TANDEM_OK) {
      status = die("the command");
      break;
    }
    printf("%.17g", t);
    for (int j = 0; j < J; ++j) printf(",%.17g,%.17g", mean[j], sd[j]);
    printf("\n");
    ++rows;
  }
  fclose(in);

  if (status == 0 && rows > 0) {
    enum { K = 10 };
    double pm[K * MAX_DIM], psd[K * MAX_DIM];
    if (tandem_tracker_preview(tr, K, pm, psd) == TANDEM_OK)
      fprintf(stderr, "follow_human: preview %d steps ahead: joint 1 %.4f +- %.4f -> %.4f +- %.4f\n", K, pm[0],
              psd[0], pm[(K - 1) * J], psd[(K - 1) * J]);
    tandem_tracker_counts n;
    long jumps = 0, slips = 0;
    tandem_tracker_counts_get(tr, &n);
    tandem_tracker_gate_counts(tr, &jumps, &slips);
    fprintf(stderr,
            "follow_human: task '%s', %d poses: %ld updates (%ld as phase slips), %ld gated (%ld as jumps), "
            "%ld re-acquisitions, %ld failures\n",
            tandem_tracker_task(tr), rows, n.updates, slips, n.gated, jumps, n.reacquisitions, n.failures);
  }
  tandem_tracker_destroy(tr);
  return status;
}
