#include "synth/camera_sensor.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "common/random.hpp"

namespace galimo::synth {
namespace {

constexpr int kMeterStep = 4;        // auto-exposure meters every 4th pixel of every 4th row
constexpr int kExposureSteps = 24;   // bisection steps in log exposure (range / 2^24: exact enough)

// A standard normal draw from one 64-bit word: the sum of its four 16-bit parts (Irwin-Hall,
// n = 4: mean 2, variance 1/3), centred and scaled. Its tails end at 3.5 sigma, which sensor
// noise of a few grey levels does not miss; it costs no log or sqrt.
inline double FastNormal(std::uint64_t bits) {
  constexpr double kScale = 1.7320508075688772 / 65536.0;  // sqrt(3) / 2^16
  const double sum = static_cast<double>((bits & 0xffff) + ((bits >> 16) & 0xffff) + ((bits >> 32) & 0xffff) +
                                         (bits >> 48));
  return (sum + 2.0 - 2.0 * 65536.0) * kScale;  // + 2: the parts are integers 0..65535, mean 32767.5
}

}  // namespace

CameraSensor::CameraSensor(const CameraSensorOptions& options, int width, int height)
    : options_(options), width_(width), height_(height) {
  assert(width >= 1 && height >= 1);
  response_.resize(kResponseSize + 2);
  for (int i = 0; i <= kResponseSize + 1; ++i) {
    response_[i] = 255.0 * std::pow(std::min(1.0, static_cast<double>(i) / kResponseSize), options_.response_gamma);
  }
}

double CameraSensor::Vignetting(double x, double y) const {
  const double dx = x - 0.5 * width_, dy = y - 0.5 * height_;
  const double half_diag2 = 0.25 * (static_cast<double>(width_) * width_ + static_cast<double>(height_) * height_);
  return 1.0 - options_.vignetting * (dx * dx + dy * dy) / half_diag2;
}

double CameraSensor::Response(double linear) const {
  const double x = std::clamp(linear, 0.0, 1.0) * kResponseSize;
  const int i = static_cast<int>(x);
  return response_[i] + (response_[i + 1] - response_[i]) * (x - i);
}

double CameraSensor::NoiseSigma(double dn) const {
  return std::sqrt(options_.read_noise_dn * options_.read_noise_dn + options_.shot_noise * std::max(dn, 0.0));
}

double CameraSensor::MeanGrey(const std::vector<float>& samples, double exposure) const {
  double sum = 0.0;
  for (float s : samples) sum += Response(exposure * s);
  return sum / static_cast<double>(samples.size());
}

double CameraSensor::AutoExposure(std::span<const float> radiance) const {
  assert(radiance.size() == static_cast<size_t>(width_) * height_);
  std::vector<float> samples;  // vignetted radiance of the metered pixels
  const int top = std::min(height_ - 1, static_cast<int>(options_.meter_top * height_));
  for (int y = top + kMeterStep / 2; y < height_; y += kMeterStep) {
    for (int x = kMeterStep / 2; x < width_; x += kMeterStep) {
      samples.push_back(static_cast<float>(radiance[static_cast<size_t>(y) * width_ + x] * Vignetting(x, y)));
    }
  }
  if (samples.empty()) samples.push_back(radiance[static_cast<size_t>(top) * width_]);
  // The mean grey level grows monotonically with the exposure: bisect on its logarithm.
  double lo = -std::log(options_.exposure_range), hi = -lo;
  for (int step = 0; step < kExposureSteps; ++step) {
    const double mid = 0.5 * (lo + hi);
    (MeanGrey(samples, std::exp(mid)) < options_.target_mean_dn ? lo : hi) = mid;
  }
  return std::exp(0.5 * (lo + hi));
}

void CameraSensor::DevelopRow(std::span<const float> radiance, int row, double exposure, std::uint64_t noise_seed,
                              std::span<std::uint8_t> out) const {
  assert(out.size() == static_cast<size_t>(width_));
  const int w = width_, h = height_;
  auto row_of = [&](int y) { return radiance.data() + static_cast<size_t>(std::clamp(y, 0, h - 1)) * w; };
  const float *above = row_of(row - 1), *here = row_of(row), *below = row_of(row + 1);
  const double a = PsfSideTap(), c = 1.0 - 2.0 * a;
  // The PSF is separable: vertical taps here, horizontal below; the border pixel is repeated.
  std::vector<double> column(w + 2);
  for (int x = 0; x < w; ++x) column[x + 1] = a * (above[x] + below[x]) + c * here[x];
  column[0] = column[1];
  column[w + 1] = column[w];
  Rng rng(Rng::DeriveSeed(noise_seed, static_cast<std::uint64_t>(row)));
  const double read2 = options_.read_noise_dn * options_.read_noise_dn;
  for (int x = 0; x < w; ++x) {
    const double blurred = a * (column[x] + column[x + 2]) + c * column[x + 1];
    double dn = Response(blurred * exposure * Vignetting(x, row));
    dn += std::sqrt(read2 + options_.shot_noise * dn) * FastNormal(rng.NextU64());
    out[x] = static_cast<std::uint8_t>(std::clamp(dn, 0.0, 255.0) + 0.5);  // rounded
  }
}

}  // namespace galimo::synth
