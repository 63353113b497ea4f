// The camera's optics and sensor (synth/camera_sensor.hpp) on synthetic radiance images: noise,
// vignetting, PSF, auto-exposure, determinism.

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "synth/camera_sensor.hpp"

namespace galimo::synth {
namespace {

constexpr int kWidth = 400;
constexpr int kHeight = 200;

std::vector<std::uint8_t> Develop(const CameraSensor& sensor, const std::vector<float>& radiance, double exposure,
                                  std::uint64_t seed, bool reverse_rows = false) {
  std::vector<std::uint8_t> image(static_cast<size_t>(kWidth) * kHeight);
  for (int k = 0; k < kHeight; ++k) {
    const int row = reverse_rows ? kHeight - 1 - k : k;
    sensor.DevelopRow(radiance, row, exposure, seed, std::span(image).subspan(static_cast<size_t>(row) * kWidth, kWidth));
  }
  return image;
}

CameraSensorOptions Noiseless() {
  CameraSensorOptions o;
  o.read_noise_dn = 0.0;
  o.shot_noise = 0.0;
  return o;
}

double Mean(const std::vector<std::uint8_t>& image, int row_begin, int row_end) {
  double sum = 0.0;
  for (int v = row_begin; v < row_end; ++v) {
    for (int u = 0; u < kWidth; ++u) sum += image[static_cast<size_t>(v) * kWidth + u];
  }
  return sum / (static_cast<double>(row_end - row_begin) * kWidth);
}

TEST(CameraSensor, NoiseSigmaInAFlatRegionMatchesTheModelAtEachGreyLevel) {
  CameraSensorOptions options;
  options.vignetting = 0.0;
  const CameraSensor sensor(options, kWidth, kHeight);
  for (double radiance : {0.1, 0.35, 0.7}) {
    const std::vector<float> flat(static_cast<size_t>(kWidth) * kHeight, static_cast<float>(radiance));
    const std::vector<std::uint8_t> image = Develop(sensor, flat, 1.0, 5);
    double sum = 0.0, sum2 = 0.0;
    for (std::uint8_t g : image) sum += g, sum2 += double(g) * g;
    const double n = static_cast<double>(image.size()), mean = sum / n;
    const double sigma = std::sqrt(sum2 / n - mean * mean);
    const double dn = sensor.Response(radiance);
    EXPECT_NEAR(mean, dn, 0.1) << radiance;
    // Rounding to 8 bit adds 1/12 to the variance.
    const double expected = std::sqrt(sensor.NoiseSigma(dn) * sensor.NoiseSigma(dn) + 1.0 / 12.0);
    EXPECT_NEAR(sigma, expected, 0.03 * expected) << "grey " << dn;
  }
  // Signal-dependent: brighter is noisier (shot noise).
  EXPECT_GT(sensor.NoiseSigma(200.0), 1.5 * sensor.NoiseSigma(10.0));
}

TEST(CameraSensor, VignettingFallsOffQuadraticallyToTheCorners) {
  CameraSensorOptions options = Noiseless();
  options.vignetting = 0.3;
  options.response_gamma = 1.0;
  const CameraSensor sensor(options, kWidth, kHeight);
  EXPECT_DOUBLE_EQ(sensor.Vignetting(0.5 * kWidth, 0.5 * kHeight), 1.0);
  EXPECT_NEAR(sensor.Vignetting(0.0, 0.0), 0.7, 1e-12);
  EXPECT_NEAR(sensor.Vignetting(kWidth, kHeight), 0.7, 1e-12);
  // Half way to the corner: r^2 = 1/4.
  EXPECT_NEAR(sensor.Vignetting(0.25 * kWidth, 0.25 * kHeight), 1.0 - 0.3 / 4, 1e-12);
  // In a developed flat image (linear response) a corner pixel is 0.7 of the centre one.
  const std::vector<float> flat(static_cast<size_t>(kWidth) * kHeight, 0.8f);
  const std::vector<std::uint8_t> image = Develop(sensor, flat, 1.0, 1);
  const double centre = image[static_cast<size_t>(kHeight / 2) * kWidth + kWidth / 2];
  EXPECT_NEAR(centre, 255.0 * 0.8, 0.5);
  EXPECT_NEAR(image[0] / centre, 0.7, 0.01);  // pixel (0, 0) is the corner, r = 1
}

TEST(CameraSensor, PsfSpreadsAPointWithTheSpecifiedSigma) {
  CameraSensorOptions options = Noiseless();
  options.vignetting = 0.0;
  options.response_gamma = 1.0;
  options.psf_sigma_px = 0.5;
  const CameraSensor sensor(options, kWidth, kHeight);
  std::vector<float> point(static_cast<size_t>(kWidth) * kHeight, 0.0f);
  const int u0 = 100, v0 = 50;
  point[static_cast<size_t>(v0) * kWidth + u0] = 1.0f;
  const std::vector<std::uint8_t> image = Develop(sensor, point, 1.0, 1);
  // Moments of the spread point: total 255, variance sigma^2 along each axis, nothing beyond 1 px.
  double total = 0.0, var_u = 0.0, var_v = 0.0;
  for (int v = v0 - 3; v <= v0 + 3; ++v) {
    for (int u = u0 - 3; u <= u0 + 3; ++u) {
      const double g = image[static_cast<size_t>(v) * kWidth + u];
      if (std::abs(u - u0) > 1 || std::abs(v - v0) > 1) {
        EXPECT_EQ(g, 0.0) << u << "," << v;
      }
      total += g;
      var_u += g * (u - u0) * (u - u0);
      var_v += g * (v - v0) * (v - v0);
    }
  }
  EXPECT_NEAR(total, 255.0, 3.0);  // 9 roundings
  EXPECT_NEAR(var_u / total, 0.25, 0.02);
  EXPECT_NEAR(var_v / total, 0.25, 0.02);
}

TEST(CameraSensor, AutoExposureBringsATooDarkSceneToTheTargetMean) {
  CameraSensorOptions options = Noiseless();
  const CameraSensor sensor(options, kWidth, kHeight);
  // A dim scene with some texture: radiance 0.01..0.05.
  std::vector<float> dark(static_cast<size_t>(kWidth) * kHeight);
  for (size_t i = 0; i < dark.size(); ++i) dark[i] = static_cast<float>(0.01 + 0.04 * ((i * 7919) % 101) / 100.0);
  EXPECT_LT(Mean(Develop(sensor, dark, 1.0, 1), kHeight / 2, kHeight), 20.0);
  const double exposure = sensor.AutoExposure(dark);
  EXPECT_GT(exposure, 3.0);
  EXPECT_NEAR(Mean(Develop(sensor, dark, exposure, 1), kHeight / 2, kHeight), options.target_mean_dn, 1.5);
  // Beyond the exposure range the exposure stops at its end.
  const std::vector<float> night(dark.size(), 1e-4f);
  EXPECT_NEAR(sensor.AutoExposure(night), options.exposure_range, 1e-4 * options.exposure_range);
}

TEST(CameraSensor, AutoExposureMetersTheLowerImageSoABrightSkySaturates) {
  CameraSensorOptions options = Noiseless();
  const CameraSensor sensor(options, kWidth, kHeight);
  // Sky (radiance 1.3) over the upper 40 %, a road (0.05) below.
  std::vector<float> street(static_cast<size_t>(kWidth) * kHeight, 0.05f);
  for (size_t i = 0; i < static_cast<size_t>(kWidth) * (kHeight * 2 / 5); ++i) street[i] = 1.3f;
  const std::vector<std::uint8_t> image = Develop(sensor, street, sensor.AutoExposure(street), 1);
  EXPECT_NEAR(Mean(image, kHeight / 2, kHeight), options.target_mean_dn, 1.5);
  EXPECT_EQ(image[static_cast<size_t>(kHeight / 4) * kWidth + kWidth / 2], 255);
}

TEST(CameraSensor, RowsAreTheSameInAnyOrderAndTheNoiseFollowsTheSeed) {
  const CameraSensor sensor(CameraSensorOptions{}, kWidth, kHeight);
  std::vector<float> ramp(static_cast<size_t>(kWidth) * kHeight);
  for (size_t i = 0; i < ramp.size(); ++i) ramp[i] = static_cast<float>((i % kWidth) / double(kWidth));
  const std::vector<std::uint8_t> forward = Develop(sensor, ramp, 1.0, 42);
  EXPECT_TRUE(Develop(sensor, ramp, 1.0, 42, /*reverse_rows=*/true) == forward);
  EXPECT_FALSE(Develop(sensor, ramp, 1.0, 43) == forward);
}

TEST(CameraSensor, OptionsNameTheBadField) {
  CameraSensorOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.meter_top = 1.0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("meter_top"), std::string::npos) << why;
}

}  // namespace
}  // namespace galimo::synth
