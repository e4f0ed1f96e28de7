// Speed-invariant window features: exact values on known paths, invariance to resampling,
// online == batch, the dead band, and bad inputs.
#include <gtest/gtest.h>

#include <cmath>

#include "tandem/core/error.hpp"
#include "tandem/recognise/features.hpp"
#include "test_util.hpp"

namespace {

using namespace tandem::recognise;

FeatureWindow window2d(double L, int M, bool relative = false) {
  FeatureWindow w;
  w.channels = 2;
  w.points = M;
  w.path_length = L;
  w.relative_to_start = relative;
  return w;
}

// A planar curve (a quarter circle of radius 1 then a straight line), sampled at n points
// evenly in time over its whole length with a speed profile that varies.
Eigen::MatrixXd curve(int n) {
  Eigen::MatrixXd P(n, 2);
  for (int k = 0; k < n; ++k) {
    const double u = static_cast<double>(k) / (n - 1);
    const double s = 3.0 * (u * u * (3.0 - 2.0 * u));  // path parameter 0..3, slow-fast-slow
    if (s < M_PI / 2) {
      P(k, 0) = std::cos(s) + 1.0;
      P(k, 1) = std::sin(s);
    } else {
      P(k, 0) = 1.0 - (s - M_PI / 2);
      P(k, 1) = 1.0;
    }
  }
  return P;
}

using tandem::test::resample_rows;

tandem::io::Demonstration demo_of(const Eigen::MatrixXd& P, double dt) {
  tandem::io::Demonstration d;
  d.source = "synthetic";
  d.dofs = {"x", "y"};
  d.position = P;
  d.time = Eigen::VectorXd::LinSpaced(P.rows(), 0.0, dt * (P.rows() - 1));
  d.velocity = Eigen::MatrixXd::Zero(P.rows(), P.cols());
  return d;
}

}  // namespace

TEST(RecogniseFeatures, StraightLineGivesPointsEvenlyInPathLength) {
  // x = t² (accelerating) along a line at 30°: the features sit at s_j = j·L/(M−1).
  const int T = 200;
  Eigen::MatrixXd P(T, 2);
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  for (int k = 0; k < T; ++k) {
    const double r = std::pow(static_cast<double>(k) / (T - 1), 2.0) * 2.0;
    P(k, 0) = 1.0 + c * r;
    P(k, 1) = -2.0 + s * r;
  }
  const FeatureWindow w = window2d(1.5, 4);
  double progress = 0.0;
  const Eigen::VectorXd f = stream_features(w, P, &progress);
  EXPECT_EQ(progress, 1.0);
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(f(2 * j), 1.0 + c * 0.5 * j, 1e-12);
    EXPECT_NEAR(f(2 * j + 1), -2.0 + s * 0.5 * j, 1e-12);
  }
  const Eigen::VectorXd fr = stream_features(window2d(1.5, 4, true), P);
  EXPECT_NEAR(fr(0), 0.0, 0.0);
  EXPECT_NEAR(fr(6), c * 1.5, 1e-12);
}

TEST(RecogniseFeatures, SameFeaturesAtHalfAndDoubleSpeed) {
  const Eigen::MatrixXd P = curve(401);
  const FeatureWindow w = window2d(2.2, 8);
  const Eigen::VectorXd f1 = stream_features(w, P);
  // 0.5× speed: twice as many samples over the same motion; the new polyline lies on the old
  // one, so the features agree to rounding.
  const Eigen::VectorXd f_slow = stream_features(w, resample_rows(P, 801));
  EXPECT_LT((f_slow - f1).cwiseAbs().maxCoeff(), 1e-12);
  // 2× speed: every second sample; the coarser polyline cuts corners slightly.
  const Eigen::VectorXd f_fast = stream_features(w, resample_rows(P, 201));
  std::printf("max feature change at 2x speed: %.2e (path-length budget %.1f)\n",
              (f_fast - f1).cwiseAbs().maxCoeff(), w.path_length);
  EXPECT_LT((f_fast - f1).cwiseAbs().maxCoeff(), 1e-4);
  // A time window would not be invariant: the positions after 30 % of the samples differ.
  EXPECT_GT((P.row(120) - resample_rows(P, 801).row(120)).norm(), 0.1);
}

TEST(RecogniseFeatures, OnlineEqualsBatchAndUnreachedPointsHoldTheLatestSample) {
  const Eigen::MatrixXd P = curve(301);
  const FeatureWindow w = window2d(2.0, 5);
  FeatureTracker tr(w);
  const Eigen::VectorXd full = stream_features(w, P);
  bool checked_partial = false;
  for (int k = 0; k < P.rows(); ++k) {
    tr.add(w, P.row(k).transpose());
    if (!tr.complete() && tr.progress(w) > 0.5 && !checked_partial) {
      // Points reached so far are final; the rest hold the latest sample.
      const int reached = static_cast<int>(std::floor(tr.travelled() / 0.5)) + 1;
      for (int j = 0; j < 5; ++j) {
        if (j < reached) {
          EXPECT_NEAR(tr.features()(2 * j), full(2 * j), 1e-12) << j;
        } else {
          EXPECT_EQ(tr.features()(2 * j), P(k, 0)) << j;
          EXPECT_EQ(tr.features()(2 * j + 1), P(k, 1)) << j;
        }
      }
      checked_partial = true;
    }
  }
  EXPECT_TRUE(checked_partial);
  EXPECT_TRUE(tr.complete());
  EXPECT_EQ(tr.features(), full);
  tr.reset();
  EXPECT_EQ(tr.samples(), 0);
  EXPECT_EQ(tr.progress(w), 0.0);
}

TEST(RecogniseFeatures, DeadBandIgnoresJitterAtRest) {
  FeatureWindow w = window2d(1.0, 3);
  w.min_step = 0.01;
  FeatureTracker tr(w);
  for (int k = 0; k < 100; ++k)  // ±2 mm jitter around the origin
    tr.add(w, Eigen::Vector2d(0.002 * std::sin(1.7 * k), 0.002 * std::cos(2.3 * k)));
  EXPECT_EQ(tr.travelled(), 0.0);
  FeatureTracker raw(window2d(1.0, 3));
  for (int k = 0; k < 100; ++k)
    raw.add(window2d(1.0, 3), Eigen::Vector2d(0.002 * std::sin(1.7 * k), 0.002 * std::cos(2.3 * k)));
  EXPECT_GT(raw.travelled(), 0.1);
}

TEST(RecogniseFeatures, CalibrationUsesAQuantileOfThePathWithinTheNominalWindow) {
  // Three straight-line demos at speeds 1, 2, 3 units/s, 2 s long, sampled at 100 Hz.
  std::vector<tandem::io::Demonstration> demos;
  for (double v : {1.0, 2.0, 3.0}) {
    Eigen::MatrixXd P(201, 2);
    for (int k = 0; k <= 200; ++k) P.row(k) << v * k * 0.01, 0.0;
    demos.push_back(demo_of(P, 0.01));
  }
  FeatureOptions o;
  o.unit = WindowUnit::fraction;
  o.length = 0.25;  // 0.5 s of the median 2 s
  o.path_quantile = 0.5;
  FeatureWindow w = calibrate_window(demos, o);
  EXPECT_NEAR(w.nominal_seconds, 0.5, 1e-12);
  EXPECT_NEAR(w.path_length, 1.0, 1e-9);  // median of 0.5, 1.0, 1.5
  o.path_quantile = 0.0;
  EXPECT_NEAR(calibrate_window(demos, o).path_length, 0.5, 1e-9);
  o.unit = WindowUnit::seconds;
  o.length = 0.123;
  o.path_quantile = 1.0;
  EXPECT_NEAR(calibrate_window(demos, o).path_length, 0.369, 1e-9);
}

TEST(RecogniseFeatures, BadInputsGiveAClearError) {
  std::vector<tandem::io::Demonstration> demos{demo_of(curve(50), 0.01)};
  FeatureOptions o;
  o.unit = WindowUnit::seconds;
  o.length = 0.001;  // shorter than one sampling period
  try {
    calibrate_window(demos, o);
    ADD_FAILURE() << "no error";
  } catch (const tandem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  o = FeatureOptions{};
  o.points = 1;
  EXPECT_THROW(calibrate_window(demos, o), tandem::Error);
  o = FeatureOptions{};
  o.length = 1.5;  // fraction > 1
  EXPECT_THROW(calibrate_window(demos, o), tandem::Error);
  EXPECT_THROW(calibrate_window({}, FeatureOptions{}), tandem::Error);
  // Nobody moves: L_w would be 0.
  std::vector<tandem::io::Demonstration> still{demo_of(Eigen::MatrixXd::Zero(50, 2), 0.01)};
  EXPECT_THROW(calibrate_window(still, FeatureOptions{}), tandem::Error);

  const FeatureWindow w = window2d(1.0, 4);
  Eigen::MatrixXd P = curve(20);
  EXPECT_THROW(stream_features(w, P.topRows(1)), tandem::Error);  // window too short
  EXPECT_THROW(stream_features(w, Eigen::MatrixXd::Zero(20, 3)), tandem::Error);
  P(5, 1) = NAN;
  EXPECT_THROW(stream_features(w, P), tandem::Error);
  FeatureWindow bad = w;
  bad.path_length = 0.0;
  EXPECT_THROW(FeatureTracker{bad}, tandem::Error);
}
