// The realism estimators (common/realism) on inputs whose answer is known by construction.

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/realism/realism_stats.hpp"

namespace galimo::realism {
namespace {

constexpr int kCols = 1241;  // KITTI image_0
constexpr int kRows = 376;

cv::Mat FlatPlusNoise(double sigma, std::uint64_t seed) {
  cv::Mat noise(kRows, kCols, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  cv::Mat image;
  noise.convertTo(image, CV_8U, 1.0, 128.0);  // rounds and saturates
  return image;
}

// Gaussian white noise shaped in the frequency domain to amplitude 1/f^a, scaled to grey 128 +- 30.
cv::Mat PowerLawImage(double a, std::uint64_t seed) {
  cv::Mat noise(kRows, kCols, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat spectrum;
  cv::dft(noise, spectrum, cv::DFT_COMPLEX_OUTPUT);
  for (int y = 0; y < kRows; ++y) {
    const double fy = double(y <= kRows / 2 ? y : y - kRows) / kRows;
    for (int x = 0; x < kCols; ++x) {
      const double fx = double(x <= kCols / 2 ? x : x - kCols) / kCols;
      const double f = std::hypot(fx, fy);
      spectrum.at<cv::Vec2f>(y, x) *= f > 0 ? static_cast<float>(std::pow(f, -a)) : 0.0f;
    }
  }
  cv::Mat field;
  cv::idft(spectrum, field, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  cv::Scalar mean, stddev;
  cv::meanStdDev(field, mean, stddev);
  cv::Mat image;
  field.convertTo(image, CV_8U, 30.0 / stddev[0], 128.0 - 30.0 * mean[0] / stddev[0]);
  return image;
}

// A checkerboard of 16 px squares (farther apart than the 15 px corner distance), 5 x 4 of them,
// grey 50 / 200 on the image's grey, top-left at (u, v): 80 x 64 px.
void DrawCheckerboard(cv::Mat* image, int u, int v) {
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 4; ++j) {
      (*image)(cv::Rect(u + 16 * i, v + 16 * j, 16, 16)).setTo((i + j) % 2 ? 50 : 200);
    }
  }
}

TEST(RealismStats, DefaultOptionsAreValidAndABadBandIsNamed) {
  RealismOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.spectrum_low_cpp = 0.3;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("spectrum_low_cpp"), std::string::npos) << why;
}

TEST(RealismStats, NoiseSigmaOfAFlatImageIsTheAddedGaussianSigma) {
  for (const double sigma : {2.0, 5.0, 10.0}) {
    const double estimate = NoiseSigma(FlatPlusNoise(sigma, 7), RealismOptions{});
    // 8-bit rounding adds 1/12 grey level^2 of variance.
    EXPECT_NEAR(estimate, std::sqrt(sigma * sigma + 1.0 / 12), 0.1 * sigma) << "sigma " << sigma;
  }
}

TEST(RealismStats, NoiseSigmaIgnoresEdgesAndSaturatedRegions) {
  cv::Mat image = FlatPlusNoise(4.0, 11);
  image.colRange(0, 300).setTo(255);  // a blown-out sky: no noise to see
  for (int u = 400; u + 50 <= kCols; u += 100) {
    cv::Mat band = image.colRange(u, u + 50);
    band += 60;  // strong vertical edges
  }
  EXPECT_NEAR(NoiseSigma(image, RealismOptions{}), 4.0, 0.4);
}

// On a real KITTI image (read in place) the estimate measures noise, not texture: noise added to
// it adds in quadrature.
TEST(RealismStats, NoiseSigmaOfARealImageGrowsInQuadratureWithAddedNoise) {
  const std::string file =
      std::string(GALIMO_FIXTURES_DIR) + "/kitti/seq00_first5/sequences/00/image_0/000000.png";
  const cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(image.empty()) << file;
  const double base = NoiseSigma(image, RealismOptions{});
  EXPECT_GT(base, 1.0);
  EXPECT_LT(base, 4.0);
  cv::Mat noise(image.size(), CV_32F);
  cv::RNG rng(13);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 3.0);
  cv::Mat noisy;
  image.convertTo(noisy, CV_32F);
  cv::Mat(noisy + noise).convertTo(noisy, CV_8U);
  const double expected = std::sqrt(base * base + 9.0 + 1.0 / 12);
  EXPECT_NEAR(NoiseSigma(noisy, RealismOptions{}), expected, 0.1 * expected);
}

TEST(RealismStats, NoiseSigmaOfASaturatedImageIsNaN) {
  EXPECT_TRUE(std::isnan(NoiseSigma(cv::Mat(kRows, kCols, CV_8U, cv::Scalar(255)), RealismOptions{})));
}

TEST(RealismStats, PowerSpectrumSlopeOfAPowerLawImageIsMinusTwoA) {
  for (const double a : {1.0, 1.5}) {
    EXPECT_NEAR(PowerSpectrumSlope(PowerLawImage(a, 3), RealismOptions{}), -2 * a, 0.15) << "a " << a;
  }
}

TEST(RealismStats, PowerSpectrumOfWhiteNoiseIsFlat) {
  EXPECT_NEAR(PowerSpectrumSlope(FlatPlusNoise(20.0, 5), RealismOptions{}), 0.0, 0.1);
}

TEST(RealismStats, HellingerDistanceIsZeroForOneShapeAndPositiveOtherwise) {
  const std::vector<double> p = {1, 4, 2, 0};
  EXPECT_DOUBLE_EQ(HellingerDistance(p, p), 0.0);
  EXPECT_NEAR(HellingerDistance(p, {10, 40, 20, 0}), 0.0, 1e-15);  // counts, not shares
  EXPECT_GT(HellingerDistance(p, {1, 4, 3, 0}), 0.01);
  EXPECT_DOUBLE_EQ(HellingerDistance({1, 0}, {0, 1}), 1.0);
}

TEST(RealismStats, GradientHistogramOfAStepCountsItsEdgePixels) {
  cv::Mat image(40, 40, CV_8U, cv::Scalar(100));
  image.colRange(20, 40).setTo(140);  // Sobel/8 of a 40-grey step: 20 grey levels/px, two columns
  const std::vector<double> counts = GradientHistogram(image, RealismOptions{});
  EXPECT_EQ(counts[0], 40 * 38);
  EXPECT_EQ(counts[10], 40 * 2);  // bin [20, 22)
}

TEST(RealismStats, SaturatedPixelsCountsBothEnds) {
  cv::Mat image(50, 100, CV_8U, cv::Scalar(128));
  image(cv::Rect(0, 0, 10, 10)).setTo(0);
  image(cv::Rect(50, 20, 5, 10)).setTo(255);
  image(cv::Rect(80, 40, 5, 5)).setTo(254);  // not saturated
  EXPECT_EQ(SaturatedPixels(image), 150);
  ImageFrameStats frame = AnalyseImage(image, RealismOptions{});
  EXPECT_DOUBLE_EQ(SummariseImages({frame}).saturated_share, 150.0 / 5000);
}

TEST(RealismStats, CheckerboardCornersLandInTheirGridCells) {
  cv::Mat image(kRows, kCols, CV_8U, cv::Scalar(128));
  DrawCheckerboard(&image, 330, 105);  // cell (col 2, row 1): u in [310, 465), v in [94, 188)
  DrawCheckerboard(&image, 960, 295);  // cell (col 6, row 3): u in [931, 1086), v in [282, 366)
  const RealismOptions options;
  const std::vector<int> cells = CornersPerCell(image, options);
  ASSERT_EQ(cells.size(), 32u);
  for (int c = 0; c < 32; ++c) {
    if (c == 1 * 8 + 2 || c == 3 * 8 + 6) {
      // 12 inner X-junctions at least, and at most one per junction of the 6 x 5 lattice.
      EXPECT_GE(cells[c], 12) << "cell " << c;
      EXPECT_LE(cells[c], 30) << "cell " << c;
    } else {
      EXPECT_EQ(cells[c], 0) << "cell " << c;
    }
  }
  const ImageStats stats = SummariseImages({AnalyseImage(image, options)});
  EXPECT_EQ(stats.corners_min, 0);
  EXPECT_EQ(stats.corners_max, std::max(cells[10], cells[30]));
  EXPECT_NEAR(stats.corners_mean, (cells[10] + cells[30]) / 32.0, 1e-12);
  EXPECT_GT(stats.corners_cv, 3.0);  // two full cells of 32: std / mean = sqrt(15) for equal ones
}

TEST(RealismStats, AFlatImageHasNoCorners) {
  const cv::Mat image(kRows, kCols, CV_8U, cv::Scalar(90));
  for (const int n : CornersPerCell(image, RealismOptions{})) EXPECT_EQ(n, 0);
  EXPECT_EQ(SummariseImages({AnalyseImage(image, RealismOptions{})}).corners_cv, 0.0);
}

TEST(RealismStats, GroundShareOfAScanWithAKnownGround) {
  LidarScan scan;
  for (int i = 0; i < 700; ++i) scan.push_back({5.0f + 0.05f * i, -3.0f + 0.01f * i, -1.73f, 0.3f});
  for (int i = 0; i < 200; ++i) scan.push_back({10.0f, 0.1f * i, 0.5f, 0.3f});   // a wall
  for (int i = 0; i < 100; ++i) scan.push_back({8.0f, 2.0f, -1.2f, 0.3f});       // a kerb 0.5 m up
  const RealismOptions options;
  EXPECT_NEAR(GroundHeight(scan, options), -1.75, 1e-9);  // centre of the bin [-1.8, -1.7)
  const ScanStats stats = SummariseScans({AnalyseScan(scan, options)});
  EXPECT_DOUBLE_EQ(stats.ground_share, 0.7);
  EXPECT_DOUBLE_EQ(stats.points_per_scan, 1000);
  EXPECT_FLOAT_EQ(stats.height_median_m, -1.73f);
}

TEST(RealismStats, AScanWithoutPointsInTheGroundBandHasNoGround) {
  const LidarScan scan = {{5, 0, 0.5f, 0.1f}, {6, 1, 1.0f, 0.1f}};
  const ScanFrameStats frame = AnalyseScan(scan, RealismOptions{});
  EXPECT_TRUE(std::isnan(frame.ground_height_m));
  EXPECT_EQ(frame.ground_points, 0);
}

TEST(RealismStats, RangeMedianAndHistogram) {
  const LidarScan scan = {{3, 4, 0, 0}, {6, 8, 0, 0}, {0, 0, 200, 0}};  // 5 m, 10 m, 200 m
  const ScanFrameStats frame = AnalyseScan(scan, RealismOptions{});
  EXPECT_DOUBLE_EQ(frame.range_median_m, 10.0);
  EXPECT_EQ(frame.range_histogram[2], 1);   // [4, 6)
  EXPECT_EQ(frame.range_histogram[5], 1);   // [10, 12)
  EXPECT_EQ(frame.range_histogram[59], 1);  // open-ended last bin
}

TEST(RealismStats, FiguresOfIdenticalStatsDifferByNothing) {
  cv::Mat image = PowerLawImage(1.0, 9);
  const ImageStats images = SummariseImages({AnalyseImage(image, RealismOptions{})});
  for (const Figure& f : CompareImages(images, images)) {
    EXPECT_EQ(f.is_distance ? f.distance : f.relative_difference, 0.0) << f.name;
  }
}

TEST(RealismStats, RelativeDifferenceIsSignedAndUndefinedOnlyAgainstZero) {
  EXPECT_DOUBLE_EQ(ValueFigure("x", 2, 3).relative_difference, 0.5);
  EXPECT_DOUBLE_EQ(ValueFigure("x", -2, -3).relative_difference, -0.5);
  EXPECT_EQ(ValueFigure("x", 0, 0).relative_difference, 0.0);
  EXPECT_TRUE(std::isnan(ValueFigure("x", 0, 1).relative_difference));
}

}  // namespace
}  // namespace galimo::realism
