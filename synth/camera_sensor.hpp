#pragma once
// The camera's optics and sensor (pure): scene radiance in, an 8-bit grey image out.
//
// Per frame: auto-exposure meters the radiance and picks the exposure that brings the mean grey
// level to a target (docs/design.md, "Camera model"); then each pixel goes through a separable
// Gaussian PSF (3 taps), vignetting, the exposure, the response curve, signal-dependent noise
// (read + shot) and rounding to 8 bit. Radiance is linear, 1 = white at nominal exposure.

#include <cstdint>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "common/options.hpp"

namespace galimo::synth {

struct CameraSensorOptions {
  double target_mean_dn = 92.0;   // auto-exposure target: mean grey level of the metered rows, (0, 255)
  double meter_top = 0.5;         // the metered rows start this far down the image (the sky above
                                  // is left to saturate), share of the height, [0, 1)
  double exposure_range = 16.0;   // the exposure stays in [1/range, range] x nominal, >= 1
  double vignetting = 0.22;       // relative fall-off at the image corners, [0, 0.8]
  double psf_sigma_px = 0.4;      // optical blur, sigma of the Gaussian PSF [px], [0, 0.8]
  double response_gamma = 0.9;    // response curve: grey = 255 x (exposed radiance)^gamma, [0.3, 1.5]
  double read_noise_dn = 1.3;     // noise sigma at black [grey levels], [0, 10]
  double shot_noise = 0.032;      // noise variance per grey level (photon noise), [0, 0.2]

  static constexpr auto Fields() {
    using O = CameraSensorOptions;
    using options::Field;
    return std::tuple{
        Field{"target_mean_dn", &O::target_mean_dn, options::Open(0, 255)},
        Field{"meter_top", &O::meter_top, options::RightOpen(0, 1)},
        Field{"exposure_range", &O::exposure_range, options::AtLeast(1)},
        Field{"vignetting", &O::vignetting, options::Closed(0, 0.8)},
        Field{"psf_sigma_px", &O::psf_sigma_px, options::Closed(0, 0.8)},
        Field{"response_gamma", &O::response_gamma, options::Closed(0.3, 1.5)},
        Field{"read_noise_dn", &O::read_noise_dn, options::Closed(0, 10)},
        Field{"shot_noise", &O::shot_noise, options::Closed(0, 0.2)},
    };
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

class CameraSensor {
 public:
  // Precondition: options.IsValid(), width and height >= 1.
  CameraSensor(const CameraSensorOptions& options, int width, int height);

  // The exposure (1 = nominal) whose image of `radiance` (row-major, width x height) has the mean
  // grey level target_mean_dn before noise in the metered rows (from meter_top x height down),
  // sampled at every 4th pixel of every 4th row; clamped to the exposure range (a scene too dark or
  // too bright for it stays off target).
  double AutoExposure(std::span<const float> radiance) const;

  // Develops row `row` of the image of `radiance` at `exposure` into out (width bytes). The row
  // draws its noise from its own stream derived from noise_seed, so its bytes do not depend on
  // which thread develops it or in which order.
  void DevelopRow(std::span<const float> radiance, int row, double exposure, std::uint64_t noise_seed,
                  std::span<std::uint8_t> out) const;

  // The parts, for tests. Vignetting gain 1 - vignetting r^2, r the distance from the image centre
  // over the half diagonal.
  double Vignetting(double x, double y) const;
  // Response curve: exposed radiance (clipped to [0, 1]) -> grey level [0, 255].
  double Response(double linear) const;
  // Noise sigma at grey level dn [grey levels]: sqrt(read^2 + shot x dn).
  double NoiseSigma(double dn) const;
  // The 3 taps (a, 1 - 2a, a) of the PSF along each axis: variance 2a = psf_sigma_px^2.
  double PsfSideTap() const { return 0.5 * options_.psf_sigma_px * options_.psf_sigma_px; }

 private:
  double MeanGrey(const std::vector<float>& samples, double exposure) const;

  static constexpr int kResponseSize = 1024;
  CameraSensorOptions options_;
  int width_;
  int height_;
  std::vector<double> response_;  // kResponseSize + 2 entries over [0, 1]
};

}  // namespace galimo::synth
